//! A small dense wrapper around clarabel for the inner least-squares QPs:
//! minimise `½ xᵀ P x + qᵀ x` subject to `G x ≤ h`.
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};

use crate::error::FitError;

/// Interior-point iteration limit of one inner QP.
pub const QP_MAX_ITER: u32 = 200;

/// Dense column-major builder for a CSC matrix; `upper` keeps only `i ≤ j` entries.
fn csc(rows: usize, cols: usize, at: impl Fn(usize, usize) -> f64, upper: bool) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(cols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..cols {
        for i in 0..rows {
            if upper && i > j {
                break;
            }
            let v = at(i, j);
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

/// Solve the QP. `p` is `n×n` row-major (only its upper triangle is read), `g` is `m×n`
/// row-major. `Solved` is accepted; `AlmostSolved` too (reduced-accuracy optimum: the
/// outer search and the final polish then see a cost within clarabel's relaxed tolerances,
/// far below the 0.2 % the fit promises); every other status is an error of ours.
pub fn solve(p: &[f64], q: &[f64], g: &[f64], h: &[f64]) -> Result<Vec<f64>, FitError> {
    let n = q.len();
    let m = h.len();
    debug_assert_eq!(p.len(), n * n);
    debug_assert_eq!(g.len(), m * n);
    let pm = csc(n, n, |i, j| p[i * n + j], true);
    let gm = csc(m, n, |i, j| g[i * n + j], false);
    solve_csc(&pm, q, &gm, h)
}

/// The separable QP `min Σ ½ p_i x_i² + q_i x_i` subject to `x_i ≥ lower_i`, in one clarabel
/// call with diagonal matrices (`O(n)` to build, unlike the dense [`solve`]).
pub fn solve_separable(p: &[f64], q: &[f64], lower: &[f64]) -> Result<Vec<f64>, FitError> {
    let n = q.len();
    let idx: Vec<usize> = (0..n).collect();
    let pm = CscMatrix::new(n, n, (0..=n).collect(), idx.clone(), p.to_vec());
    // −x_i ≤ −lower_i
    let gm = CscMatrix::new(n, n, (0..=n).collect(), idx, vec![-1.0; n]);
    let h: Vec<f64> = lower.iter().map(|l| -l).collect();
    solve_csc(&pm, q, &gm, &h)
}

/// What a clarabel status means, in words (the status names are the solver's, not ours).
fn reason(status: SolverStatus) -> &'static str {
    match status {
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            "no physical curve satisfies the constraints"
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            "the least-squares cost is unbounded below: the data do not pin down the parameters"
        }
        SolverStatus::NumericalError | SolverStatus::InsufficientProgress => {
            "numerical failure of the interior-point method, typically because the data barely depend on a parameter"
        }
        SolverStatus::MaxTime => "time limit of the subproblem",
        _ => "the solver stopped without a solution",
    }
}

fn solve_csc(pm: &CscMatrix<f64>, q: &[f64], gm: &CscMatrix<f64>, h: &[f64]) -> Result<Vec<f64>, FitError> {
    const STAGE: &str = "inner least-squares QP";
    let m = h.len();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(QP_MAX_ITER)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|_| FitError::Solver {
            stage: STAGE.into(),
            reason: "invalid solver settings (a bug in paradyn-fit)".into(),
        })?;
    let cones = [NonnegativeConeT(m)];
    let mut solver = DefaultSolver::new(pm, q, gm, h, &cones, settings).map_err(|_| FitError::Solver {
        stage: STAGE.into(),
        reason: "the problem data are not finite or not consistent".into(),
    })?;
    solver.solve();
    let status = solver.solution.status;
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved
            if solver.solution.x.iter().all(|v| v.is_finite()) =>
        {
            Ok(solver.solution.x.clone())
        }
        SolverStatus::MaxIterations => Err(FitError::IterationLimit {
            stage: "inner least-squares QP (clarabel)".into(),
            limit: u64::from(QP_MAX_ITER),
        }),
        other => Err(FitError::Solver {
            stage: STAGE.into(),
            reason: reason(other).into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_constrained_least_squares() {
        // min (x − 3)² + (y + 1)² s.t. x ≤ 2, y ≥ 0 → (2, 0).
        let p = [2.0, 0.0, 0.0, 2.0];
        let q = [-6.0, 2.0];
        let g = [1.0, 0.0, 0.0, -1.0];
        let h = [2.0, 0.0];
        let x = solve(&p, &q, &g, &h).unwrap();
        assert!((x[0] - 2.0).abs() < 1e-8 && x[1].abs() < 1e-8, "{x:?}");
    }

    #[test]
    fn infeasible_is_an_error() {
        // x ≤ −1 and x ≥ 1.
        let r = solve(&[1.0], &[0.0], &[1.0, -1.0], &[-1.0, -1.0]);
        assert!(matches!(r, Err(FitError::Solver { .. })), "{r:?}");
        // Our words, not clarabel's status name.
        let text = r.unwrap_err().to_string();
        assert!(
            text.contains("no physical curve") && !text.contains("Infeasible"),
            "{text}"
        );
    }

    #[test]
    fn separable_matches_the_closed_form() {
        // min ½·2x² − 6x (x = 3) with x ≥ 4 → 4; min ½·4y² + 4y (y = −1) with y ≥ −5 → −1.
        let x = solve_separable(&[2.0, 4.0], &[-6.0, 4.0], &[4.0, -5.0]).unwrap();
        assert!((x[0] - 4.0).abs() < 1e-7 && (x[1] + 1.0).abs() < 1e-7, "{x:?}");
    }
}
