//! The exact solve of the coarsest multigrid level: a banded Cholesky factorisation
//! `A = L Lᵀ` of its operator in the natural cell order (x fastest), whose bandwidth is one
//! plane of cells, n₀n₁ (Golub & Van Loan, *Matrix Computations*, §4.3, band Cholesky:
//! the column-by-column Cholesky of a band matrix, whose factor keeps the band).
//!
//! It replaces the 40 double Gauss–Seidel sweeps that approximated the coarse solve: on the
//! 5 × 5 × 9 coarsest level of a 20 × 20 × 33 grid those took a sixth of every CG
//! iteration, while the factorisation costs n·w² once per operator and 2n·w per solve.
//!
//! A pure-Neumann operator is singular (constants are its null space). Its last cell is then
//! pinned to φ = 0: its row and column are replaced by the identity, which leaves a
//! symmetric positive definite system whose solution solves the compatible problem up to a
//! constant. The constant does not matter in the V-cycle: the operator of every finer level
//! also annihilates it, and the preconditioner removes the mean of its result.

use super::level::Level;

/// `L` of `A = L Lᵀ`, stored by rows as `band[i·(w+1) + d] = L[i][i−d]`, d = 0..=w.
#[derive(Debug, Clone)]
pub(super) struct BandCholesky {
    n: usize,
    w: usize,
    band: Vec<f64>,
    /// The pinned cell of a singular operator (its value is set to 0).
    pinned: Option<usize>,
}

/// Largest factorisation cost n·w² taken (multiply–adds, once per operator rebuild): the
/// wet dump's 5 × 5 × 17 coarsest level costs 2.7e5, the 20 × 20 × 33 grid's 5 × 5 × 9
/// 1.4e5; a level that would cost more keeps its sweeps.
const MAX_FACTOR_COST: usize = 2_000_000;

impl BandCholesky {
    /// Factor the operator of `level`, or `None` when the level has a periodic axis (its
    /// wrap-around neighbours lie outside the band), would cost more than
    /// [`MAX_FACTOR_COST`], or a pivot is not positive (not expected of an ε-weighted
    /// Laplacian; the sweeps then stay).
    pub(super) fn factor(level: &Level, singular: bool) -> Option<BandCholesky> {
        let [n0, n1, n2] = level.n;
        if (0..3).any(|a| level.periodic[a] && level.n[a] > 1) {
            return None;
        }
        let n = n0 * n1 * n2;
        let w = n0 * n1;
        if n.saturating_mul(w).saturating_mul(w) > MAX_FACTOR_COST {
            return None;
        }
        let pinned = singular.then_some(n - 1);
        // The lower band of A: A[c][c−1], A[c][c−n₀], A[c][c−n₀n₁] are minus the face
        // coefficients between the cells (zero on walls), A[c][c] the diagonal.
        let stride = w + 1;
        let mut band = vec![0.0; n * stride];
        for k in 0..n2 {
            for j in 0..n1 {
                for i in 0..n0 {
                    let c = i + n0 * (j + n1 * k);
                    let row = &mut band[c * stride..(c + 1) * stride];
                    if Some(c) == pinned {
                        row[0] = 1.0;
                        continue;
                    }
                    row[0] = level.diag[c];
                    let (fx, fy) = ((n0 + 1) * (j + n1 * k), n0 * (j + (n1 + 1) * k));
                    if i > 0 {
                        row[1] = -level.coef[0][fx + i];
                    }
                    if j > 0 {
                        row[n0] = -level.coef[1][fy + i];
                    }
                    if k > 0 {
                        row[w] = -level.coef[2][c];
                    }
                }
            }
        }
        // The pinned cell is the last one, so its column has no entries below the diagonal,
        // and its row's were left at zero above: the identity in its row and column.
        for i in 0..n {
            let lo = i.saturating_sub(w);
            for jj in lo..=i {
                // L[i][jj] = (A[i][jj] − Σ_{k<jj} L[i][k] L[jj][k]) / L[jj][jj]
                let mut s = band[i * stride + (i - jj)];
                let klo = lo.max(jj.saturating_sub(w));
                for kk in klo..jj {
                    s -= band[i * stride + (i - kk)] * band[jj * stride + (jj - kk)];
                }
                if jj == i {
                    if s <= 0.0 || !s.is_finite() {
                        return None;
                    }
                    band[i * stride] = s.sqrt();
                } else {
                    band[i * stride + (i - jj)] = s / band[jj * stride];
                }
            }
        }
        Some(BandCholesky { n, w, band, pinned })
    }

    /// x = A⁻¹ b (the pinned cell's value 0 for a singular operator).
    pub(super) fn solve(&self, b: &[f64], x: &mut [f64]) {
        let (n, w, stride) = (self.n, self.w, self.w + 1);
        // L y = b
        for i in 0..n {
            let mut s = if Some(i) == self.pinned { 0.0 } else { b[i] };
            let lo = i.saturating_sub(w);
            for (jj, xj) in (lo..i).zip(&x[lo..i]) {
                s -= self.band[i * stride + (i - jj)] * xj;
            }
            x[i] = s / self.band[i * stride];
        }
        // Lᵀ x = y
        for i in (0..n).rev() {
            let mut s = x[i];
            let hi = (i + w + 1).min(n);
            for (r, xr) in (i + 1..hi).zip(&x[i + 1..hi]) {
                s -= self.band[r * stride + (r - i)] * xr;
            }
            x[i] = s / self.band[i * stride];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level of `n` cells, walls on the non-periodic sides, β varying face to face.
    fn level(n: [usize; 3], periodic: [bool; 3], dirichlet: [[bool; 2]; 3]) -> Level {
        let beta = [0, 1, 2].map(|a| {
            let mut d = n;
            d[a] += 1;
            let faces = d[0] * d[1] * d[2];
            (0..faces)
                .map(|f| 0.3 + 0.7 * (((f * 7919 + a * 31) % 97) as f64 / 97.0))
                .collect::<Vec<f64>>()
        });
        let mut beta = beta;
        for (a, b) in beta.iter_mut().enumerate() {
            let mut d = n;
            d[a] += 1;
            for (f, v) in b.iter_mut().enumerate() {
                let idx = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])];
                let end = idx[a] == 0 || idx[a] == n[a];
                if end && periodic[a] {
                    // Equal at both ends: the value of the row's first face.
                    *v = 0.5;
                } else if end && !dirichlet[a][usize::from(idx[a] == n[a])] {
                    *v = 0.0;
                }
            }
        }
        Level::new(n, [0.7, 1.0, 1.3], periodic, dirichlet, beta)
    }

    fn residual(l: &Level, x: &[f64], b: &[f64]) -> f64 {
        let mut ax = vec![0.0; x.len()];
        l.apply(x, &mut ax);
        let r = b
            .iter()
            .zip(&ax)
            .map(|(b, a)| (b - a) * (b - a))
            .sum::<f64>();
        r.sqrt() / b.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    #[test]
    fn a_fixed_pressure_level_is_solved_to_round_off() {
        let mut dirichlet = [[false; 2]; 3];
        dirichlet[2][1] = true;
        let l = level([5, 4, 9], [false; 3], dirichlet);
        let f = BandCholesky::factor(&l, false).expect("factors");
        let b: Vec<f64> = (0..l.cells())
            .map(|c| ((c * 4409) % 113) as f64 / 113.0 - 0.3)
            .collect();
        let mut x = vec![0.0; b.len()];
        f.solve(&b, &mut x);
        let rel = residual(&l, &x, &b);
        assert!(rel < 1e-13, "relative residual {rel:e}");
    }

    #[test]
    fn a_pure_neumann_level_is_solved_up_to_a_constant() {
        let l = level([5, 5, 9], [false; 3], [[false; 2]; 3]);
        let f = BandCholesky::factor(&l, true).expect("factors");
        // A compatible right-hand side (zero sum), as the V-cycle hands down.
        let mut b: Vec<f64> = (0..l.cells())
            .map(|c| ((c * 4409) % 113) as f64 / 113.0)
            .collect();
        let mean = b.iter().sum::<f64>() / b.len() as f64;
        b.iter_mut().for_each(|v| *v -= mean);
        let mut x = vec![0.0; b.len()];
        f.solve(&b, &mut x);
        assert_eq!(x[l.cells() - 1], 0.0, "the pinned cell");
        let rel = residual(&l, &x, &b);
        assert!(rel < 1e-12, "relative residual {rel:e}");
        // Unpinned, the same operator is singular: its last pivot is (round-off) zero.
        assert!(BandCholesky::factor(&l, false)
            .is_none_or(|f| { f.band[(f.n - 1) * (f.w + 1)] < 1e-6 * f.band[0] }));
    }

    #[test]
    fn periodic_levels_and_costly_bands_keep_their_sweeps() {
        assert!(BandCholesky::factor(
            &level([4, 4, 6], [true, false, false], [[false; 2]; 3]),
            true
        )
        .is_none());
        // 40 x 40 x 10: n·w² = 4e7.
        assert!(
            BandCholesky::factor(&level([40, 40, 10], [false; 3], [[false; 2]; 3]), true).is_none()
        );
        // One cell across y (quasi-2D) is not a periodic wrap.
        assert!(BandCholesky::factor(
            &level([11, 1, 11], [false, true, false], [[false; 2]; 3]),
            true
        )
        .is_some());
    }
}
