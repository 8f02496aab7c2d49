//! Marginal covariances of selected variables, from the **undamped** information matrix.
//!
//! `H = Jᵀ Σ⁻¹ J` is linearised at the given values and factorised (`P H Pᵀ = L Lᵀ`); the
//! covariance blocks of the requested variables are `Σ_KK = Yᵀ Y` with `Y = L⁻¹ P E_K`, one
//! sparse forward solve per requested column. No dense inverse is ever formed.

use crate::error::SolverError;
use crate::graph::FactorGraph;
use crate::key::Key;
use crate::optimizer::prepare;
use crate::system::LinearSystem;
use crate::values::Values;
use nalgebra::DMatrix;

/// Marginal covariances at a linearisation point (typically an optimiser's result).
pub struct Marginals {
    sys: LinearSystem,
}

impl Marginals {
    /// Linearises `graph` at `values` and factorises the undamped `H`.
    pub fn new(graph: &FactorGraph, values: &Values) -> Result<Marginals, SolverError> {
        let (mut sys, state) = prepare(graph, values)?;
        sys.linearize(graph.factors(), &state);
        sys.factorize(0.0, false, 0.0, 0.0)?;
        Ok(Marginals { sys })
    }
    /// Marginal covariance of one variable (3×3 for SE(2) in tangent order x, y, θ at the
    /// variable — body frame, matching the retraction; 2×2 for R² in the world frame).
    pub fn marginal_covariance(&self, key: Key) -> Result<DMatrix<f64>, SolverError> {
        let v = *self
            .sys
            .layout
            .index
            .get(&key)
            .ok_or(SolverError::UnknownKey(key))?;
        self.sys.covariance(&[v])
    }
    /// Marginal information (inverse of the marginal covariance).
    pub fn marginal_information(&self, key: Key) -> Result<DMatrix<f64>, SolverError> {
        let c = self.marginal_covariance(key)?;
        c.try_inverse().ok_or(SolverError::Singular { key })
    }
    /// Joint covariance of `keys` (blocks in the order given).
    pub fn joint_covariance(&self, keys: &[Key]) -> Result<DMatrix<f64>, SolverError> {
        let mut vars = Vec::with_capacity(keys.len());
        for k in keys {
            vars.push(
                *self
                    .sys
                    .layout
                    .index
                    .get(k)
                    .ok_or(SolverError::UnknownKey(*k))?,
            );
        }
        self.sys.covariance(&vars)
    }
    /// Marginal covariance of each key (block diagonal of the joint), in the order given.
    pub fn marginal_covariances(&self, keys: &[Key]) -> Result<Vec<DMatrix<f64>>, SolverError> {
        let joint = self.joint_covariance(keys)?;
        let mut out = Vec::with_capacity(keys.len());
        let mut o = 0;
        for k in keys {
            let d = self.sys.layout.dims[self.sys.layout.index[k]];
            out.push(joint.view((o, o), (d, d)).into_owned());
            o += d;
        }
        Ok(out)
    }
}
