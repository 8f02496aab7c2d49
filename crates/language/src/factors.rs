//! The factor table: one Gaussian per transition action (SE(2)) and per spatial relation (R²).
//!
//! The default is `data/factor_table.toml`, compiled in; [`FactorTable::from_toml_file`]
//! loads a user's table in the same format, and `--set actions.forward.sigma_x_m=3` style
//! overrides work through `nlslam-config` because every field is a named number.
//!
//! Conventions (the agent builds its factors from these):
//! * an action factor is the relative pose `T_wi_wj = T_world_wi⁻¹ · T_world_wj` of the next
//!   waypoint in the frame of the current one, `(dx_m, dy_m, dtheta_rad)`, x forward, y left,
//!   θ counter-clockwise, with a diagonal covariance `diag(σx², σy², σθ²)`;
//! * a relation factor is the landmark position in the waypoint frame,
//!   `p_wi = R(θ_wi)ᵀ (l − t_wi)`, with `diag(σx², σy²)`; for `between` the `other` landmark
//!   takes the mirrored mean `(dx, −dy)`.

use crate::spec::{ActionKind, RelationKind};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The default table, `data/factor_table.toml`.
pub const DEFAULT_FACTOR_TABLE_TOML: &str = include_str!("../data/factor_table.toml");

/// A Gaussian on a relative SE(2) pose (next waypoint in the current waypoint's frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Se2Gaussian {
    /// Mean forward displacement, metres.
    pub dx_m: f64,
    /// Mean leftward displacement, metres.
    pub dy_m: f64,
    /// Mean heading change, radians, counter-clockwise.
    pub dtheta_rad: f64,
    /// Standard deviation of dx, metres.
    pub sigma_x_m: f64,
    /// Standard deviation of dy, metres.
    pub sigma_y_m: f64,
    /// Standard deviation of dθ, radians.
    pub sigma_theta_rad: f64,
}

impl Se2Gaussian {
    /// Mean `[dx_m, dy_m, dtheta_rad]`.
    pub fn mean(&self) -> [f64; 3] {
        [self.dx_m, self.dy_m, self.dtheta_rad]
    }
    /// Standard deviations `[σx_m, σy_m, σθ_rad]`.
    pub fn sigmas(&self) -> [f64; 3] {
        [self.sigma_x_m, self.sigma_y_m, self.sigma_theta_rad]
    }
    /// Diagonal covariance matrix (m², m², rad²), row-major.
    pub fn covariance(&self) -> [[f64; 3]; 3] {
        let s = self.sigmas();
        let mut c = [[0.0; 3]; 3];
        for i in 0..3 {
            c[i][i] = s[i] * s[i];
        }
        c
    }
}

/// A Gaussian on a landmark position in a waypoint's frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct R2Gaussian {
    /// Mean forward offset of the landmark, metres.
    pub dx_m: f64,
    /// Mean leftward offset of the landmark, metres.
    pub dy_m: f64,
    /// Standard deviation of the forward offset, metres.
    pub sigma_x_m: f64,
    /// Standard deviation of the leftward offset, metres.
    pub sigma_y_m: f64,
}

impl R2Gaussian {
    /// Mean `[dx_m, dy_m]`.
    pub fn mean(&self) -> [f64; 2] {
        [self.dx_m, self.dy_m]
    }
    /// Mirrored mean `[dx_m, -dy_m]` (the `other` landmark of `between`).
    pub fn mirrored_mean(&self) -> [f64; 2] {
        [self.dx_m, -self.dy_m]
    }
    /// Standard deviations `[σx_m, σy_m]`.
    pub fn sigmas(&self) -> [f64; 2] {
        [self.sigma_x_m, self.sigma_y_m]
    }
    /// Diagonal covariance (m²), row-major.
    pub fn covariance(&self) -> [[f64; 2]; 2] {
        [[self.sigma_x_m.powi(2), 0.0], [0.0, self.sigma_y_m.powi(2)]]
    }
}

/// One [`Se2Gaussian`] per [`ActionKind`] (field names are the snake_case action names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ActionFactors {
    pub forward: Se2Gaussian,
    pub turn_left: Se2Gaussian,
    pub turn_right: Se2Gaussian,
    pub turn_around: Se2Gaussian,
    pub go_through: Se2Gaussian,
    pub pass: Se2Gaussian,
    pub go_to: Se2Gaussian,
}

/// One [`R2Gaussian`] per [`RelationKind`] (field names are the snake_case relation names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RelationFactors {
    pub at: R2Gaussian,
    pub near: R2Gaussian,
    pub left_of: R2Gaussian,
    pub right_of: R2Gaussian,
    pub in_front_of: R2Gaussian,
    pub behind: R2Gaussian,
    pub past: R2Gaussian,
    pub between: R2Gaussian,
}

/// The factor table: Gaussians for every action and relation. See the module docs for frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactorTable {
    /// Inter-waypoint factors, from action verbs.
    pub actions: ActionFactors,
    /// Waypoint-landmark factors, from spatial relations.
    pub relations: RelationFactors,
}

/// Errors loading a factor table.
#[derive(Debug, thiserror::Error)]
pub enum FactorTableError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed or has the wrong shape.
    #[error("{origin}: {message}")]
    Toml {
        /// File name, or `<default>` / `<string>`.
        origin: String,
        /// What the TOML parser said (names the key).
        message: String,
    },
    /// A value is out of range.
    #[error("{origin}: {field}: {reason}")]
    Value {
        /// File name, or `<default>` / `<string>`.
        origin: String,
        /// Dotted key, e.g. `actions.forward.sigma_x_m`.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

impl Default for FactorTable {
    /// The table in `data/factor_table.toml` (checked by a unit test to parse and validate).
    fn default() -> Self {
        Self::from_toml_str(DEFAULT_FACTOR_TABLE_TOML, "<default>")
            .expect("the compiled-in factor table is valid (unit-tested)")
    }
}

impl FactorTable {
    /// Parse and validate a table from TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, FactorTableError> {
        let table: FactorTable = toml::from_str(text).map_err(|e| FactorTableError::Toml {
            origin: origin.to_string(),
            message: e.to_string().trim().replace('\n', " "),
        })?;
        table
            .validate()
            .map_err(|(field, reason)| FactorTableError::Value {
                origin: origin.to_string(),
                field,
                reason,
            })?;
        Ok(table)
    }

    /// Load a user's table (same format as `data/factor_table.toml`).
    pub fn from_toml_file(path: &Path) -> Result<Self, FactorTableError> {
        let text = std::fs::read_to_string(path).map_err(|source| FactorTableError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The table as TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Check every mean is finite and every sigma finite and > 0; returns `(dotted key, reason)`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for kind in ActionKind::ALL {
            let g = self.action(kind);
            let name = kind.as_str();
            for (k, v) in [
                ("dx_m", g.dx_m),
                ("dy_m", g.dy_m),
                ("dtheta_rad", g.dtheta_rad),
            ] {
                check_mean(&format!("actions.{name}.{k}"), v)?;
            }
            for (k, v) in [
                ("sigma_x_m", g.sigma_x_m),
                ("sigma_y_m", g.sigma_y_m),
                ("sigma_theta_rad", g.sigma_theta_rad),
            ] {
                check_sigma(&format!("actions.{name}.{k}"), v)?;
            }
        }
        for kind in RelationKind::ALL {
            let g = self.relation(kind);
            let name = kind.as_str();
            for (k, v) in [("dx_m", g.dx_m), ("dy_m", g.dy_m)] {
                check_mean(&format!("relations.{name}.{k}"), v)?;
            }
            for (k, v) in [("sigma_x_m", g.sigma_x_m), ("sigma_y_m", g.sigma_y_m)] {
                check_sigma(&format!("relations.{name}.{k}"), v)?;
            }
        }
        Ok(())
    }

    /// The Gaussian of an action.
    pub fn action(&self, kind: ActionKind) -> &Se2Gaussian {
        let a = &self.actions;
        match kind {
            ActionKind::Forward => &a.forward,
            ActionKind::TurnLeft => &a.turn_left,
            ActionKind::TurnRight => &a.turn_right,
            ActionKind::TurnAround => &a.turn_around,
            ActionKind::GoThrough => &a.go_through,
            ActionKind::Pass => &a.pass,
            ActionKind::GoTo => &a.go_to,
        }
    }

    /// The Gaussian of a relation.
    pub fn relation(&self, kind: RelationKind) -> &R2Gaussian {
        let r = &self.relations;
        match kind {
            RelationKind::At => &r.at,
            RelationKind::Near => &r.near,
            RelationKind::LeftOf => &r.left_of,
            RelationKind::RightOf => &r.right_of,
            RelationKind::InFrontOf => &r.in_front_of,
            RelationKind::Behind => &r.behind,
            RelationKind::Past => &r.past,
            RelationKind::Between => &r.between,
        }
    }
}

fn check_mean(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() {
        Ok(())
    } else {
        Err((field.to_string(), format!("mean must be finite, got {v}")))
    }
}

fn check_sigma(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((
            field.to_string(),
            format!("sigma must be finite and > 0, got {v}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_table_parses_and_follows_the_paper() {
        let t = FactorTable::default();
        let f = t.action(ActionKind::Forward);
        // Paper: forward is x > 0, y = 0, θ = 0 with high x variance and low y/θ variance.
        assert_eq!(f.mean(), [2.0, 0.0, 0.0]);
        assert!(f.sigma_x_m > 3.0 * f.sigma_y_m && f.sigma_x_m > 3.0 * f.sigma_theta_rad);
        assert!(t.action(ActionKind::TurnLeft).dtheta_rad > 1.5);
        assert!(t.action(ActionKind::TurnRight).dtheta_rad < -1.5);
        assert_eq!(t.relation(RelationKind::At).mean(), [0.0, 0.0]);
        assert!(t.relation(RelationKind::LeftOf).dy_m > 0.0);
        assert!(t.relation(RelationKind::RightOf).dy_m < 0.0);
        let c = t.action(ActionKind::Forward).covariance();
        assert_eq!(c[0][0], 4.0);
        assert_eq!(c[0][1], 0.0);
    }

    #[test]
    fn toml_round_trip() {
        let t = FactorTable::default();
        let back = FactorTable::from_toml_str(&t.to_toml_string(), "<string>").unwrap();
        assert_eq!(t, back);
    }

    #[test]
    fn bad_tables_name_the_field() {
        let bad = DEFAULT_FACTOR_TABLE_TOML.replacen("sigma_x_m = 2.0", "sigma_x_m = -1.0", 1);
        let e = FactorTable::from_toml_str(&bad, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("actions.forward.sigma_x_m"), "{e}");
        let missing =
            DEFAULT_FACTOR_TABLE_TOML.replace("[relations.between]", "[relations.betwen]");
        let e = FactorTable::from_toml_str(&missing, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("betwen"), "{e}");
        let e = FactorTable::from_toml_file(Path::new("/nonexistent/t.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/t.toml"));
    }

    #[test]
    fn config_overrides_reach_the_fields() {
        // The JSON form has dotted keys like actions.forward.sigma_x_m.
        let v = serde_json::to_value(FactorTable::default()).unwrap();
        assert_eq!(v["actions"]["forward"]["sigma_x_m"], 2.0);
    }
}
