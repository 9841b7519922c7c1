//! Candidate closure forms for the fit stage, each as a Rust function and
//! the matching closure-file expression (checked against each other when
//! the file is written). Conventions: conventions.md (F normalisation,
//! superficial Re, y and μ/μ0 of kinetic theory).

use super::lsq::Model;
use crate::closures::rdf::carnahan_starling as g0;

const EPS: &str = "(1-phi)";
const G0: &str = "((1 - 0.5*phi)/(1-phi)^3)";

fn model(name: &str, params: &[(&str, f64)], f: impl Fn(&[f64], &[f64]) -> f64 + Send + Sync + 'static, expression: String) -> Model {
    Model {
        name: name.to_string(),
        params: params.iter().map(|(n, _)| n.to_string()).collect(),
        start: params.iter().map(|(_, v)| *v).collect(),
        f: Box::new(f),
        expression,
        physical: None,
    }
}

/// Stokes-limit drag candidates in φ (van der Hoef 2005 form and a richer one).
/// x = [φ].
pub fn stokes_candidates() -> Vec<Model> {
    vec![
        model(
            "vdh2005-form",
            &[("a", 10.0), ("b", 1.5)],
            |x, p| {
                let e = 1.0 - x[0];
                p[0] * x[0] / (e * e) + e * e * (1.0 + p[1] * x[0].sqrt())
            },
            format!("a*phi/{EPS}^2 + {EPS}^2*(1 + b*sqrt(phi))"),
        ),
        model(
            "vdh2005-form+c",
            &[("a", 10.0), ("b", 1.5), ("c", 0.1)],
            |x, p| {
                let e = 1.0 - x[0];
                p[0] * x[0] / (e * e) + e * e * (1.0 + p[1] * x[0].sqrt() + p[2] * x[0])
            },
            format!("a*phi/{EPS}^2 + {EPS}^2*(1 + b*sqrt(phi) + c*phi)"),
        ),
    ]
}

/// Stokes part evaluated with fitted parameters (names as in the candidates).
pub fn stokes_value(form: &str, phi: f64, p: &[f64]) -> f64 {
    let e = 1.0 - phi;
    match form {
        "vdh2005-form+c" => p[0] * phi / (e * e) + e * e * (1.0 + p[1] * phi.sqrt() + p[2] * phi),
        _ => p[0] * phi / (e * e) + e * e * (1.0 + p[1] * phi.sqrt()),
    }
}

/// Beetstra 2007 inertial term with coefficients c = (c1, c2, c3, c4):
/// c1 Re/ε² (1/ε + c2 ε φ + c3 Re^−c4) / (1 + 10^(3φ) Re^−(1+4φ)/2).
/// Published: c1 = 0.413/24, c2 = 3, c3 = 8.4, c4 = 0.343.
pub fn beetstra_inertial(phi: f64, re: f64, c: [f64; 4]) -> f64 {
    if re <= 0.0 {
        return 0.0;
    }
    let e = 1.0 - phi;
    c[0] * re / (e * e) * (1.0 / e + c[1] * e * phi + c[2] * re.powf(-c[3])) / (1.0 + 10f64.powf(3.0 * phi) * re.powf(-(1.0 + 4.0 * phi) / 2.0))
}

/// The published Beetstra coefficients.
pub const BEETSTRA: [f64; 4] = [0.413 / 24.0, 3.0, 8.4, 0.343];

/// Expression of the inertial term in parameter names c1..c4.
pub fn inertial_expression() -> String {
    let r = "max(Re, 1e-300)";
    format!("c1*{r}/{EPS}^2*(1/{EPS} + c2*{EPS}*phi + c3*{r}^(-c4))/(1 + 10^(3*phi)*{r}^(-(1 + 4*phi)/2))")
}

/// Finite-Re candidates on top of a fixed Stokes part `stokes(φ)`;
/// x = [φ, Re]. Free coefficients: (c1), (c1, c3), (c1, c2, c3).
pub fn inertial_candidates(stokes: impl Fn(f64) -> f64 + Clone + Send + Sync + 'static) -> Vec<(Model, Vec<usize>)> {
    let b = BEETSTRA;
    let mk = |name: &str, free: Vec<usize>| {
        let s = stokes.clone();
        let free2 = free.clone();
        let params: Vec<(&str, f64)> = free.iter().map(|&k| (["c1", "c2", "c3", "c4"][k], b[k])).collect();
        let names: Vec<&'static str> = free.iter().map(|&k| ["c1", "c2", "c3", "c4"][k]).collect();
        let mut m = model(
            name,
            &params,
            move |x, p| {
                let mut c = BEETSTRA;
                for (i, &k) in free2.iter().enumerate() {
                    c[k] = p[i];
                }
                s(x[0]) + beetstra_inertial(x[0], x[1], c)
            },
            inertial_expression(),
        );
        // every term of Beetstra's inertial bracket is positive
        m.physical = Some(Box::new(move |p: &[f64]| {
            p.iter().zip(&names).find(|(v, _)| !(**v > 0.0)).map(|(v, n)| format!("{n} = {v:.4} must be > 0"))
        }));
        (m, free)
    };
    vec![mk("beetstra2007-form(c1)", vec![0]), mk("beetstra2007-form(c1,c3)", vec![0, 2]), mk("beetstra2007-form(c1,c2,c3)", vec![0, 1, 2])]
}

/// Bidisperse candidates, x = [φ, y_i]: the van der Hoef 2005 factor and a
/// one-parameter refit that keeps F_i/F = 1 at y_i = 1.
pub fn bidisperse_candidates() -> Vec<Model> {
    vec![
        model("vdh2005-bidisperse", &[], |x, _| (1.0 - x[0]) * x[1] + x[0] * x[1] * x[1], format!("{EPS}*y_i + phi*y_i^2")),
        model(
            "vdh2005-bidisperse+a",
            &[("a", 0.1)],
            |x, p| (1.0 - x[0]) * x[1] + x[0] * x[1] * x[1] + p[0] * x[0] * x[1] * (1.0 - x[1]),
            format!("{EPS}*y_i + phi*y_i^2 + a*phi*y_i*(1 - y_i)"),
        ),
    ]
}

/// Solids-pressure candidates, x = [φ, e]: Carnahan-Starling × (1+e)/2 and
/// corrections in φ and (1 − e).
pub fn pressure_candidates() -> Vec<Model> {
    vec![
        model("carnahan-starling", &[], |x, _| 2.0 * (1.0 + x[1]) * x[0] * g0(x[0]), format!("2*(1 + e)*phi*{G0}")),
        model(
            "carnahan-starling*(1+a phi)",
            &[("a", 0.05)],
            |x, p| 2.0 * (1.0 + x[1]) * x[0] * g0(x[0]) * (1.0 + p[0] * x[0]),
            format!("2*(1 + e)*phi*{G0}*(1 + a*phi)"),
        ),
        model(
            "carnahan-starling*(1+a phi+b(1-e))",
            &[("a", 0.05), ("b", 0.05)],
            |x, p| 2.0 * (1.0 + x[1]) * x[0] * g0(x[0]) * (1.0 + p[0] * x[0] + p[1] * (1.0 - x[1])),
            format!("2*(1 + e)*phi*{G0}*(1 + a*phi + b*(1 - e))"),
        ),
    ]
}

/// Viscosity candidates, x = [φ, e]: the Enskog form (1/g0)(1 + a Y + c Y²),
/// Y = 4 φ g0, with fitted a, c, and an inelastic factor (1 + d (1 − e)).
pub fn viscosity_candidates() -> Vec<Model> {
    vec![
        model(
            "enskog-form",
            &[("a", 0.8), ("c", 0.7712)],
            |x, p| {
                let g = g0(x[0]);
                let y = 4.0 * x[0] * g;
                (1.0 + p[0] * y + p[1] * y * y) / g
            },
            format!("(1 + a*4*phi*{G0} + c*(4*phi*{G0})^2)/{G0}"),
        ),
        model(
            "enskog-form*(1+d(1-e))",
            &[("a", 0.8), ("c", 0.7712), ("d", 0.1)],
            |x, p| {
                let g = g0(x[0]);
                let y = 4.0 * x[0] * g;
                (1.0 + p[0] * y + p[1] * y * y) / g * (1.0 + p[2] * (1.0 - x[1]))
            },
            format!("(1 + a*4*phi*{G0} + c*(4*phi*{G0})^2)/{G0}*(1 + d*(1 - e))"),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::expr::Expr;
    use std::collections::BTreeMap;

    fn check(m: &Model, vars: &[&str], pts: &[Vec<f64>]) {
        let params: BTreeMap<String, f64> = m.params.iter().cloned().zip(m.start.iter().cloned()).collect();
        let e = Expr::parse(&m.expression, vars, &params).unwrap_or_else(|err| panic!("{}: {err}", m.name));
        for x in pts {
            let a = (m.f)(x, &m.start);
            let b = e.eval(x);
            assert!(((a - b) / a).abs() < 1e-12, "{} at {x:?}: {a} vs {b}", m.name);
        }
    }

    #[test]
    fn expressions_match_functions() {
        let p1: Vec<Vec<f64>> = [0.05, 0.2, 0.45, 0.6].iter().map(|&p| vec![p]).collect();
        for m in stokes_candidates() {
            check(&m, &["phi"], &p1);
        }
        let pe: Vec<Vec<f64>> = [0.05, 0.3, 0.55].iter().flat_map(|&p| [0.5, 0.9, 1.0].map(move |e| vec![p, e])).collect();
        for m in pressure_candidates().iter().chain(viscosity_candidates().iter()) {
            check(m, &["phi", "e"], &pe);
        }
        let py: Vec<Vec<f64>> = [0.1, 0.4].iter().flat_map(|&p| [0.5, 1.0, 1.8].map(move |y| vec![p, y])).collect();
        for m in bidisperse_candidates() {
            check(&m, &["phi", "y_i"], &py);
        }
        // the full drag expression at published coefficients reproduces beetstra2007
        let expr = format!("{} + {}", stokes_candidates()[0].expression, inertial_expression());
        let mut params = BTreeMap::new();
        for (k, v) in [("a", 10.0), ("b", 1.5), ("c1", BEETSTRA[0]), ("c2", 3.0), ("c3", 8.4), ("c4", 0.343)] {
            params.insert(k.to_string(), v);
        }
        let e = Expr::parse(&expr, &["phi", "Re"], &params).unwrap();
        for (phi, re) in [(0.1, 0.0), (0.3, 10.0), (0.5, 300.0)] {
            let want = crate::closures::drag::beetstra2007(phi, re);
            assert!((e.eval(&[phi, re]) / want - 1.0).abs() < 1e-12);
        }
    }
}
