//! Which queued runs start now. First in, first out: the oldest queued run starts as soon
//! as its cost (one core per node we start) fits in what the budget has left, and no
//! younger run overtakes it (a large run is never starved by a stream of small ones).
//! A run that could never fit is refused at submission ([`fits_at_all`]).

/// The ids of the queued runs (`(id, cost)`, oldest first) to start now, with `in_use`
/// cores held by running runs out of `budget`.
pub fn to_start(queued: &[(String, usize)], in_use: usize, budget: usize) -> Vec<String> {
    let mut free = budget.saturating_sub(in_use);
    let mut out = Vec::new();
    for (id, cost) in queued {
        if *cost > free {
            break;
        }
        free -= cost;
        out.push(id.clone());
    }
    out
}

/// Whether a run of `cost` can ever start under `budget`; the refusal names both.
pub fn fits_at_all(cost: usize, budget: usize) -> Result<(), String> {
    if cost > budget {
        Err(format!(
            "the run needs {cost} cores (one per node) and the service has a budget of \
             {budget} (`plunge serve --cores`)"
        ))
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(v: &[(&str, usize)]) -> Vec<(String, usize)> {
        v.iter().map(|(a, b)| (a.to_string(), *b)).collect()
    }

    #[test]
    fn oldest_first_within_the_budget() {
        let queued = q(&[("a", 2), ("b", 2), ("c", 1)]);
        assert_eq!(to_start(&queued, 0, 4), vec!["a", "b"]);
        assert_eq!(to_start(&queued, 2, 4), vec!["a"]);
        assert_eq!(to_start(&queued, 3, 4), Vec::<String>::new());
    }

    /// A small run behind a large one waits: no overtaking.
    #[test]
    fn no_overtaking() {
        let queued = q(&[("big", 2), ("small", 1)]);
        assert!(to_start(&queued, 1, 2).is_empty());
        assert_eq!(to_start(&queued, 0, 3), vec!["big", "small"]);
    }

    #[test]
    fn a_run_larger_than_the_budget_is_refused() {
        assert!(fits_at_all(2, 2).is_ok());
        let e = fits_at_all(2, 1).expect_err("too large");
        assert!(e.contains("--cores"), "{e}");
    }
}
