//! The force domains' bounds corrected by their measured times (decision 91), as LAMMPS'
//! `balance … weight time` weights each processor's atoms by the time they took
//! (`ImbalanceTime`): the static cost of the particles (`forces::particle_costs`: listed
//! pairs, contacts, particles) misses what it does not count, such as the kicks, which go
//! by particles and not by contacts, or a core the host gives less time, so that after an
//! impact the domain of the falling beads took 8–15 % longer than the one of the pile.
//!
//! Between two choices of the bounds (at each build of the neighbour list) every domain's
//! task is timed. At the next choice, each old domain's time per unit of static cost, against
//! their mean, weights the static cost of the particles in its range, and the bounds split
//! the weighted cost evenly. The bounds change which pairs are cross pairs and which thread
//! sweeps which particles, never a result: the sums go in list order either way.

/// Weights are kept within these bounds, so that one slowed interval cannot throw the split.
const WEIGHT_RANGE: (f64, f64) = (0.5, 2.0);

/// Fixed point of the weights in the weighted cost (1/1024).
const WEIGHT_ONE: f64 = 1024.0;

/// The domains' static costs and measured times since the bounds were chosen.
#[derive(Debug, Clone)]
pub(crate) struct DomainLoad {
    /// The bounds being measured (empty: none).
    bounds: Vec<usize>,
    /// Each domain's static cost.
    cost: Vec<u64>,
    /// Each domain's task time (s) since the bounds were chosen.
    secs: Vec<f64>,
    /// Domain 0's times are multiplied by this (1 but in tests, which skew the split).
    pub(crate) skew: f64,
    /// Choices of the bounds that used measured weights.
    pub(crate) weighted: u64,
}

impl Default for DomainLoad {
    fn default() -> Self {
        DomainLoad {
            bounds: Vec::new(),
            cost: Vec::new(),
            secs: Vec::new(),
            skew: 1.0,
            weighted: 0,
        }
    }
}

impl DomainLoad {
    /// Start timing the domains `bounds`, whose particles' static costs are the prefix
    /// sums `prefix` (n + 1 values).
    pub(crate) fn start(&mut self, bounds: &[usize], prefix: &[u64]) {
        self.bounds = bounds.to_vec();
        self.cost = bounds
            .windows(2)
            .map(|w| prefix[w[1]] - prefix[w[0]])
            .collect();
        self.secs = vec![0.0; self.cost.len()];
    }

    /// Forget the measurements (the particles changed, or one thread).
    pub(crate) fn clear(&mut self) {
        self.bounds.clear();
    }

    /// Domain `d`'s task took `secs`.
    pub(crate) fn add(&mut self, d: usize, secs: f64) {
        if let Some(s) = self.secs.get_mut(d) {
            *s += if d == 0 { self.skew * secs } else { secs };
        }
    }

    /// The static cost prefix `prefix` of the particles now (n + 1 values), weighted in each
    /// measured domain's range by its time per unit of cost against the domains' mean; `None`
    /// when there is nothing measured for these particles (another count, a domain with no
    /// cost or no time).
    pub(crate) fn weighted_prefix(&mut self, prefix: &[u64]) -> Option<Vec<u64>> {
        let n = prefix.len().checked_sub(1)?;
        if self.bounds.len() < 3 || self.bounds.last() != Some(&n) {
            return None;
        }
        let rates: Vec<f64> = self
            .secs
            .iter()
            .zip(&self.cost)
            .map(|(&s, &c)| s / c as f64)
            .collect();
        if rates.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
            return None;
        }
        let mean = rates.iter().sum::<f64>() / rates.len() as f64;
        let mut out = Vec::with_capacity(prefix.len());
        out.push(0u64);
        for (w, &rate) in self.bounds.windows(2).zip(&rates) {
            let weight = (rate / mean).clamp(WEIGHT_RANGE.0, WEIGHT_RANGE.1);
            let fixed = (weight * WEIGHT_ONE).round() as u64;
            for i in w[0]..w[1] {
                let last = out[out.len() - 1];
                out.push(last + (prefix[i + 1] - prefix[i]) * fixed);
            }
        }
        self.weighted += 1;
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A domain that took twice as long per unit of cost weighs twice as much; the weights
    /// stay within their range; nothing measured, or another particle count, gives no
    /// weights.
    #[test]
    fn a_slower_domain_weighs_more_within_bounds() {
        // 100 particles of cost 3 each.
        let prefix: Vec<u64> = (0..=100).map(|i| 3 * i).collect();
        let mut load = DomainLoad::default();
        assert!(load.weighted_prefix(&prefix).is_none(), "nothing measured");
        load.start(&[0, 50, 100], &prefix);
        assert_eq!(load.cost, vec![150, 150]);
        assert!(load.weighted_prefix(&prefix).is_none(), "no time yet");
        load.add(0, 2e-3);
        load.add(1, 1e-3);
        let w = load.weighted_prefix(&prefix).expect("weights");
        // Rates 2 and 1 against their mean 1.5: weights 4/3 and 2/3.
        let (w0, w1) = (
            (4.0 / 3.0 * WEIGHT_ONE).round() as u64,
            (2.0 / 3.0 * WEIGHT_ONE).round() as u64,
        );
        assert_eq!(w[50], 150 * w0);
        assert_eq!(w[100], 150 * w0 + 150 * w1);
        // Split evenly, the slow range gets fewer particles: half the weight, 50, is 37½ of
        // its particles at 4/3 each.
        let b = crate::forces::domain_bounds(&w, 2);
        assert!(b == vec![0, 38, 100] || b == vec![0, 37, 100], "{b:?}");
        // A domain a million times faster is held to the range's bound (and the other, at
        // twice the mean less a millionth, rounds to 2).
        load.start(&[0, 50, 100], &prefix);
        load.add(0, 1.0);
        load.add(1, 1e-6);
        let w = load.weighted_prefix(&prefix).expect("weights");
        assert_eq!(w[50], 150 * (WEIGHT_RANGE.1 * WEIGHT_ONE) as u64);
        assert_eq!(w[100] - w[50], 150 * (WEIGHT_RANGE.0 * WEIGHT_ONE) as u64);
        // Other particles than those measured: none.
        assert!(load.weighted_prefix(&prefix[..60]).is_none());
        load.clear();
        assert!(load.weighted_prefix(&prefix).is_none());
        assert_eq!(load.weighted, 2);
    }
}
