//! `tsm-testbed model`: the model's quantities at one state, for a person
//! (text) or a tool (JSON with exactly the keys p, J, M, h, tau, F).

use crate::model::Model;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// p = f(q), J, M(q), h = H + G, τ = ID(q, q̇, q̈), F_model(q, q̇, q̈) (DESIGN §2).
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    /// Tool position p = f(q) in the world frame (m), eq. (2).
    pub p: Vec<f64>,
    /// Task Jacobian J = ∂f/∂q (m × n, rows of m/rad | 1), one row per task axis.
    #[serde(rename = "J")]
    pub j: Vec<Vec<f64>>,
    /// Joint-space mass matrix M(q) (n × n, kg·m² | kg), eq. (1), by CRBA.
    #[serde(rename = "M")]
    pub m: Vec<Vec<f64>>,
    /// Bias h = H(q, q̇) + G(q) (N·m | N), eq. (1).
    pub h: Vec<f64>,
    /// Inverse dynamics τ = M q̈ + H + G (N·m | N), by RNEA.
    pub tau: Vec<f64>,
    /// F_model = ∂ID/∂q · q̇ + ∂ID/∂q̇ · q̈ (N·m/s | N/s), the F̂ of eq. (8) (DESIGN §2).
    #[serde(rename = "F")]
    pub f: Vec<f64>,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect()
}

fn vec(v: &DVector<f64>) -> Vec<f64> {
    v.iter().copied().collect()
}

impl ModelReport {
    /// Evaluate every quantity of `model` at q (rad | m), q̇, q̈.
    pub fn at(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) -> ModelReport {
        ModelReport {
            p: vec(&model.task_position(q)),
            j: rows(&model.task_jacobian(q)),
            m: rows(&model.mass_matrix(q)),
            h: vec(&model.bias(q, qd)),
            tau: vec(&model.inverse_dynamics(q, qd, qdd)),
            f: vec(&model.f_model(q, qd, qdd)),
        }
    }

    /// The report as pretty JSON with exactly the keys p, J, M, h, tau, F.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain numbers serialize")
    }

    /// A human-readable block, one quantity per paragraph.
    pub fn to_text(&self, model: &Model) -> String {
        let mut s = String::new();
        let names: Vec<&str> = model.chain.links.iter().map(|l| l.joint.name.as_str()).collect();
        s += &format!(
            "robot \"{}\": n = {} ({}), tool point = origin of link \"{}\", task axes {}\n",
            model.chain.name,
            crate::error::count(model.dof(), "joint"),
            names.join(", "),
            model.tool.link,
            model.task_axis_names().join(",")
        );
        let v = |x: &[f64]| {
            x.iter()
                // Fixed point while it fits the column, e-notation beyond
                // (a 1e300 kg link's M was 300 digits wide).
                .map(|v| {
                    if v.abs() >= 1e5 {
                        format!("{v:>14.6e}")
                    } else {
                        format!("{v:>14.8}")
                    }
                })
                .collect::<Vec<_>>()
                .join(" ")
        };
        s += &format!("p   = [{}]  m (task position)\n", v(&self.p));
        s += "J   = (m × n, m/rad | m/m)\n";
        for r in &self.j {
            s += &format!("      [{}]\n", v(r));
        }
        s += "M   = (n × n, kg·m² | kg)\n";
        for r in &self.m {
            s += &format!("      [{}]\n", v(r));
        }
        s += &format!("h   = [{}]  H + G (N·m | N)\n", v(&self.h));
        s += &format!("tau = [{}]  ID(q, q̇, q̈) (N·m | N)\n", v(&self.tau));
        s += &format!(
            "F   = [{}]  F_model = ∂ID/∂q·q̇ + ∂ID/∂q̇·q̈ (N·m/s | N/s)\n",
            v(&self.f)
        );
        s
    }
}
