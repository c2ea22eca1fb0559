//! The reduction to the paper's equations (10)–(12): with the added-mass rate term off and a
//! constant density, the Cartesian model must reproduce an independent integration of the
//! paper's (V, θ, H) form of the standard three-stage drop.
//!
//! The paper writes (10)–(12) in dimensionless variables (time over V_crf/g, speed over
//! V_cr); multiplied out they read
//!   (m + m_a) dV/dt = T cos δ − ½ρV²[(CdS)_s + (CdS)_p S*] − m g sin θ          (10)
//!   dθ/dt = −(g cos θ + T sin δ / m) / V                                          (11)
//!   dH/dt = V sin θ,   dX/dt = V cos θ                                             (12)
//! with m_a = k ρ ((CdS)_p S*)^{3/2} (eq. 8) and S* from eq. 13. This file integrates that
//! form with classical RK4 at a fixed 1e-4 s step, breakpoints hit exactly, the ground found
//! by bisection on RK4 sub-steps — nothing shared with the library but the scenario.
use paradyn_sim::model::G;
use paradyn_sim::{fly_summary, Model};
use serde_json::json;

const RHO: f64 = 1.1;

#[derive(Clone, Copy)]
struct Chute {
    cds0: f64,
    k: f64,
    a: f64,
    b: f64,
    t_s: f64,
    t_f: f64,
}

struct Phase {
    mass: f64,
    thrust: f64,
    chutes: Vec<Chute>,
}

const CDS_STORE: f64 = 0.2 * 0.037;

fn s_star(c: &Chute, t: f64) -> f64 {
    let tau = ((t - c.t_s) / c.t_f).clamp(0.0, 1.0);
    c.a * tau.powf(c.b) + (1.0 - c.a) * tau * tau
}

/// d(V, θ, H, X)/dt of eqs. (10)–(12).
fn paper_rhs(p: &Phase, t: f64, s: [f64; 4]) -> [f64; 4] {
    let [v, th, _h, _x] = s;
    let mut cds = CDS_STORE;
    let mut ma = 0.0;
    for c in &p.chutes {
        let cd = c.cds0 * s_star(c, t);
        cds += cd;
        ma += c.k * RHO * cd.powf(1.5);
    }
    let dv = (p.thrust - 0.5 * RHO * v * v * cds - p.mass * G * th.sin()) / (p.mass + ma);
    let dth = -(G * th.cos()) / v; // δ = 0: T sin δ = 0
    [dv, dth, v * th.sin(), v * th.cos()]
}

fn rk4(p: &Phase, t: f64, s: [f64; 4], dt: f64) -> [f64; 4] {
    let add = |a: [f64; 4], b: [f64; 4], f: f64| {
        [a[0] + f * b[0], a[1] + f * b[1], a[2] + f * b[2], a[3] + f * b[3]]
    };
    let k1 = paper_rhs(p, t, s);
    let k2 = paper_rhs(p, t + dt / 2.0, add(s, k1, dt / 2.0));
    let k3 = paper_rhs(p, t + dt / 2.0, add(s, k2, dt / 2.0));
    let k4 = paper_rhs(p, t + dt, add(s, k3, dt));
    let mut out = s;
    for i in 0..4 {
        out[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

/// Integrate to `t1` (or to the ground); returns (t, state, landed).
fn advance(p: &Phase, mut t: f64, mut s: [f64; 4], t1: f64) -> (f64, [f64; 4], bool) {
    let n = ((t1 - t) / 1e-4).ceil().max(1.0) as usize;
    let dt = (t1 - t) / n as f64;
    for _ in 0..n {
        let next = rk4(p, t, s, dt);
        if next[2] <= 0.0 {
            // Bisection on the sub-step length for H = 0.
            let (mut lo, mut hi) = (0.0, dt);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if rk4(p, t, s, mid)[2] > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return (t + hi, rk4(p, t, s, hi), true);
        }
        s = next;
        t += dt;
    }
    (t1, s, false)
}

#[test]
fn cartesian_model_reduces_to_the_papers_equations() {
    let mut v: serde_json::Value = serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
    v["atmosphere"] = json!({"model": "constant", "density": RHO});
    v["model"] = json!({"added_mass_rate_term": false});
    v["solver"] = json!({"rtol": 1e-11, "atol": 1e-11});
    let got = fly_summary(&Model::from_value(&v).unwrap()).unwrap();

    // Stage I: pilot filling from t = 0 at V0 = 41.15 m/s (A = 1, B = 2, C = 5), drag packed.
    let v0 = 41.15;
    let pilot = Chute {
        cds0: 0.5 * 2.26,
        k: 0.3,
        a: 1.0,
        b: 2.0,
        t_s: 0.0,
        t_f: 5.0 * 2.26f64.sqrt() / v0,
    };
    let stage1 = Phase {
        mass: 74.1,
        thrust: 0.0,
        chutes: vec![pilot],
    };
    let mut s = [v0, 0.0, 457.2, 0.0];
    let (t, s1, _) = advance(&stage1, 0.0, s, pilot.t_f);
    let (t, s2, _) = advance(&stage1, t, s1, 9.0);
    s = s2;
    // 9 s: pilot released (mass 73.6 kg), 400 N for 0.05 s along the velocity.
    let free = |thrust| Phase {
        mass: 73.6,
        thrust,
        chutes: vec![],
    };
    let (t, s3, _) = advance(&free(400.0), t, s, 9.05);
    let (t, s4, _) = advance(&free(0.0), t, s3, 12.0);
    // 12 s: rocket, 200 N for 0.1 s; the drag chute starts filling at 12.5 s.
    let (t, s5, _) = advance(&free(200.0), t, s4, 12.1);
    let (t, s6, _) = advance(&free(0.0), t, s5, 12.5);
    let v_fill = s6[0];
    let drag = Chute {
        cds0: 0.75 * 40.5,
        k: 0.66,
        a: 1.0,
        b: 3.0,
        t_s: 12.5,
        t_f: 2.0 * 40.5f64.sqrt() / v_fill,
    };
    let stage3 = Phase {
        mass: 73.6,
        thrust: 0.0,
        chutes: vec![drag],
    };
    let (t, s7, _) = advance(&stage3, t, s6, 12.5 + drag.t_f);
    let (t_imp, s_imp, landed) = advance(&stage3, t, s7, 200.0);
    assert!(landed);

    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let dp = &got.parachutes[1];
    assert!(
        rel(dp.fill_start_velocity.unwrap(), v_fill) < 1e-8,
        "{:?} vs {v_fill}",
        dp.fill_start_velocity
    );
    assert!(
        rel(got.impact.time, t_imp) < 1e-8,
        "{} vs {t_imp}",
        got.impact.time
    );
    assert!(
        rel(got.impact.velocity, s_imp[0]) < 1e-8,
        "{} vs {}",
        got.impact.velocity,
        s_imp[0]
    );
    assert!(
        rel(got.impact.range, s_imp[3]) < 1e-8,
        "{} vs {}",
        got.impact.range,
        s_imp[3]
    );
}
