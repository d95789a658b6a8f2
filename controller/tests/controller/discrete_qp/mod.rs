//! Brute-force reference: the energy-optimal profile discretised into `N`
//! steps of constant control and solved as a QP by ADMM (OSQP's iteration),
//! independent of the closed forms under test.
//!
//! Variables `u_0..u_{N-1}`; cost `h/2 * sum u_k^2`; constraints
//! `u_min <= u_k <= u_max`, `v_min <= v_{k+1} <= v_max` with
//! `v_{k+1} = v0 + h * sum_{j<=k} u_j`, and the exact end position
//! `p_N = v0 T + h^2 * sum_j u_j (N - j - 1/2) = D`. A piecewise-constant
//! control meeting these is admissible for the continuous problem too, so
//! the discrete optimum can only cost more than the continuous one.
//!
//! The ADMM linear system `h I + sigma I + rho_1 I + rho_2 h^2 C'C +
//! rho_3 c c'` (C the cumulative-sum matrix) is solved in O(N): `C^{-1}` is a
//! difference operator, so `alpha I + beta C'C = C' (alpha L + beta I) C`
//! with `L` tridiagonal, plus Sherman-Morrison for the rank-one end row.

use controller::Bounds;

/// The discretised problem.
pub(crate) struct DiscreteProblem {
    pub v0_mps: f64,
    pub duration_s: f64,
    pub distance_m: f64,
    pub bounds: Bounds,
    pub steps: usize,
}

/// The discrete optimum and how well ADMM converged.
pub(crate) struct DiscreteSolution {
    pub step_s: f64,
    /// `u_k`, constant over `[k h, (k+1) h)`.
    pub controls_mps2: Vec<f64>,
    /// `v_0..v_N`.
    pub speeds_mps: Vec<f64>,
    pub end_position_m: f64,
    pub cost: f64,
    /// Largest constraint violation left (m/s^2, m/s, or m/s for the
    /// end row, which is scaled by `1/T`).
    pub primal_residual: f64,
    pub converged: bool,
}

struct Rows {
    n: usize,
    h: f64,
    /// End-position row divided by `T`.
    end_row: Vec<f64>,
}

impl Rows {
    fn new(n: usize, h: f64, t: f64) -> Rows {
        let end_row = (0..n)
            .map(|j| h * h * (n as f64 - j as f64 - 0.5) / t)
            .collect();
        Rows { n, h, end_row }
    }

    /// `A x` as (control rows, speed rows, end row).
    fn apply(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>, f64) {
        let mut acc = 0.0;
        let speeds = x
            .iter()
            .map(|u| {
                acc += self.h * u;
                acc
            })
            .collect();
        let end = x.iter().zip(&self.end_row).map(|(a, b)| a * b).sum();
        (x.to_vec(), speeds, end)
    }

    /// `A' y`.
    fn apply_t(&self, y1: &[f64], y2: &[f64], y3: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        let mut tail = 0.0;
        for j in (0..self.n).rev() {
            tail += y2[j];
            out[j] = y1[j] + self.h * tail + self.end_row[j] * y3;
        }
        out
    }
}

/// Solves `(alpha L + beta I) y = r` with `L` = diag(2,..,2,1), off-diagonal -1.
fn tridiagonal_solve(alpha: f64, beta: f64, r: &[f64]) -> Vec<f64> {
    let n = r.len();
    let diag = |j: usize| {
        if j + 1 < n {
            2.0 * alpha + beta
        } else {
            alpha + beta
        }
    };
    let off = -alpha;
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut denom = diag(0);
    c[0] = off / denom;
    d[0] = r[0] / denom;
    for j in 1..n {
        denom = diag(j) - off * c[j - 1];
        c[j] = off / denom;
        d[j] = (r[j] - off * d[j - 1]) / denom;
    }
    let mut y = vec![0.0; n];
    y[n - 1] = d[n - 1];
    for j in (0..n - 1).rev() {
        y[j] = d[j] - c[j] * y[j + 1];
    }
    y
}

/// Solves `(alpha I + beta C'C) y = r` as `y = D K^{-1} D' r`, `D = C^{-1}`.
fn cumsum_system_solve(alpha: f64, beta: f64, r: &[f64]) -> Vec<f64> {
    let n = r.len();
    let dt_r: Vec<f64> = (0..n)
        .map(|j| r[j] - if j + 1 < n { r[j + 1] } else { 0.0 })
        .collect();
    let w = tridiagonal_solve(alpha, beta, &dt_r);
    (0..n)
        .map(|k| w[k] - if k > 0 { w[k - 1] } else { 0.0 })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn inf_norm(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Runs ADMM to tight tolerances and returns the discrete optimum.
pub(crate) fn solve(p: &DiscreteProblem) -> DiscreteSolution {
    let n = p.steps;
    let t = p.duration_s;
    let h = t / n as f64;
    let b = &p.bounds;
    let rows = Rows::new(n, h, t);
    let (u_lo, u_hi) = (b.u_min_mps2, b.u_max_mps2);
    let (v_lo, v_hi) = (b.v_min_mps - p.v0_mps, b.v_max_mps - p.v0_mps);
    let end_target = (p.distance_m - p.v0_mps * t) / t;

    let sigma = 1e-9;
    let relax = 1.6;
    let mut rho = 0.1;
    let eq_factor = 1e3;

    let mut x = vec![0.0; n];
    let (mut z1, mut z2) = (vec![0.0; n], vec![0.0; n]);
    let mut z3 = 0.0;
    let (mut y1, mut y2) = (vec![0.0; n], vec![0.0; n]);
    let mut y3 = 0.0;

    let max_iterations = 400_000;
    let eps = 1e-9;
    let mut converged = false;
    let mut primal_residual = f64::INFINITY;

    for iteration in 0..max_iterations {
        let (rho1, rho2, rho3) = (rho, rho, rho * eq_factor);
        let alpha = h + sigma + rho1;
        let beta = rho2 * h * h;
        // rhs = sigma x + A'(R z - y)
        let r1: Vec<f64> = (0..n).map(|k| rho1 * z1[k] - y1[k]).collect();
        let r2: Vec<f64> = (0..n).map(|k| rho2 * z2[k] - y2[k]).collect();
        let mut rhs = rows.apply_t(&r1, &r2, rho3 * z3 - y3);
        for (r, xi) in rhs.iter_mut().zip(&x) {
            *r += sigma * xi;
        }
        // Sherman-Morrison for + rho3 c c'.
        let base = cumsum_system_solve(alpha, beta, &rhs);
        let base_c = cumsum_system_solve(alpha, beta, &rows.end_row);
        let k = rho3 * dot(&rows.end_row, &base) / (1.0 + rho3 * dot(&rows.end_row, &base_c));
        let x_tilde: Vec<f64> = base.iter().zip(&base_c).map(|(a, c)| a - k * c).collect();
        let (a1, a2, a3) = rows.apply(&x_tilde);

        for k in 0..n {
            x[k] = relax * x_tilde[k] + (1.0 - relax) * x[k];
            let zr1 = relax * a1[k] + (1.0 - relax) * z1[k];
            let zn1 = (zr1 + y1[k] / rho1).clamp(u_lo, u_hi);
            y1[k] += rho1 * (zr1 - zn1);
            z1[k] = zn1;
            let zr2 = relax * a2[k] + (1.0 - relax) * z2[k];
            let zn2 = (zr2 + y2[k] / rho2).clamp(v_lo, v_hi);
            y2[k] += rho2 * (zr2 - zn2);
            z2[k] = zn2;
        }
        let zr3 = relax * a3 + (1.0 - relax) * z3;
        let zn3 = end_target;
        y3 += rho3 * (zr3 - zn3);
        z3 = zn3;

        if iteration % 50 == 49 {
            let (ax1, ax2, ax3) = rows.apply(&x);
            let prim: Vec<f64> = ax1
                .iter()
                .zip(&z1)
                .map(|(a, z)| a - z)
                .chain(ax2.iter().zip(&z2).map(|(a, z)| a - z))
                .chain(std::iter::once(ax3 - z3))
                .collect();
            let aty = rows.apply_t(&y1, &y2, y3);
            let dual: Vec<f64> = x.iter().zip(&aty).map(|(xi, g)| h * xi + g).collect();
            let r_p = inf_norm(&prim);
            let r_d = inf_norm(&dual);
            primal_residual = r_p;
            let scale_p = inf_norm(&ax2)
                .max(inf_norm(&z2))
                .max(inf_norm(&ax1))
                .max(1.0);
            let scale_d = (h * inf_norm(&x)).max(inf_norm(&aty)).max(1e-12);
            if r_p <= eps * scale_p && r_d <= eps * scale_d.max(h) {
                converged = true;
                break;
            }
            // OSQP's residual balancing; the O(N) solve makes refactoring free.
            let ratio = ((r_p / scale_p) / (r_d / scale_d).max(1e-300)).sqrt();
            if ratio.is_finite() && !(0.2..=5.0).contains(&ratio) {
                rho = (rho * ratio).clamp(1e-8, 1e8);
            }
        }
    }

    let mut speeds = Vec::with_capacity(n + 1);
    let mut v = p.v0_mps;
    let mut pos = 0.0;
    speeds.push(v);
    for u in &x {
        pos += v * h + u * h * h / 2.0;
        v += u * h;
        speeds.push(v);
    }
    let cost = 0.5 * h * x.iter().map(|u| u * u).sum::<f64>();
    DiscreteSolution {
        step_s: h,
        controls_mps2: x,
        speeds_mps: speeds,
        end_position_m: pos,
        cost,
        primal_residual,
        converged,
    }
}
