//! Marginal covariances from the Bayes tree: each clique's joint over its frontal and separator
//! variables from its parent's (running intersection), root first, without forming `H⁻¹`.

use super::{BayesTree, NONE};
use crate::error::SolverError;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{MatMut, MatRef, Par};
use nalgebra::DMatrix;
use std::collections::HashMap;

impl BayesTree {
    /// Marginal covariance blocks of `vars` (in tangent coordinates at θ): per clique on the
    /// path from the root, `Σ_FF = L⁻ᵀL⁻¹ + A Σ_SS Aᵀ`, `Σ_FS = A Σ_SS` with `A = −L⁻ᵀBᵀ`;
    /// `Σ_SS` comes from the parent's joint (running intersection). Shared ancestors are
    /// computed once per call.
    pub fn marginals(&self, vars: &[u32]) -> Result<Vec<DMatrix<f64>>, SolverError> {
        let mut memo: HashMap<u32, DMatrix<f64>> = HashMap::new();
        let mut out = Vec::with_capacity(vars.len());
        for &v in vars {
            let c0 = self.var_clique[v as usize];
            if c0 == NONE {
                return Err(SolverError::UnknownKey(self.keys[v as usize]));
            }
            let mut path = Vec::new();
            let mut c = c0;
            while c != NONE && !memo.contains_key(&c) {
                path.push(c);
                c = self.cliques[c as usize].parent;
            }
            for &c in path.iter().rev() {
                let s = self.clique_joint(c, &memo);
                memo.insert(c, s);
            }
            let cl = &self.cliques[c0 as usize];
            let mut o = 0usize;
            for &f in &cl.frontals {
                let d = self.dims[f as usize] as usize;
                if f == v {
                    out.push(memo[&c0].view((o, o), (d, d)).into_owned());
                    break;
                }
                o += d;
            }
        }
        Ok(out)
    }

    fn clique_joint(&self, c: u32, memo: &HashMap<u32, DMatrix<f64>>) -> DMatrix<f64> {
        let cl = &self.cliques[c as usize];
        let (nf, ns) = (cl.nf, cl.ns);
        let n = nf + ns;
        // L⁻¹ (nf × nf)
        let mut linv = vec![0.0f64; nf * nf];
        for i in 0..nf {
            linv[i * nf + i] = 1.0;
        }
        let l = MatRef::from_column_major_slice(&cl.cond, n, nf).submatrix(0, 0, nf, nf);
        solve_lower_triangular_in_place(
            l,
            MatMut::from_column_major_slice_mut(&mut linv, nf, nf),
            Par::Seq,
        );
        let li = DMatrix::from_column_slice(nf, nf, &linv);
        let cond_ff = li.transpose() * &li;
        if ns == 0 {
            return cond_ff;
        }
        // Σ_SS from the parent's joint
        let p = cl.parent;
        let pj = &memo[&p];
        let pc = &self.cliques[p as usize];
        let mut pidx: HashMap<u32, usize> = HashMap::new();
        let mut o = 0usize;
        for &u in pc.frontals.iter().chain(pc.sep.iter()) {
            pidx.insert(u, o);
            o += self.dims[u as usize] as usize;
        }
        let mut rows: Vec<usize> = Vec::with_capacity(ns);
        for &u in &cl.sep {
            let b = pidx[&u];
            for q in 0..self.dims[u as usize] as usize {
                rows.push(b + q);
            }
        }
        let sss = DMatrix::from_fn(ns, ns, |i, j| pj[(rows[i], rows[j])]);
        // A = −L⁻ᵀ Bᵀ = −(L⁻¹)ᵀ Bᵀ
        let b = DMatrix::from_fn(ns, nf, |i, j| cl.cond[j * n + nf + i]);
        let a = -(li.transpose() * b.transpose());
        let sfs = &a * &sss;
        let sff = cond_ff + &sfs * a.transpose();
        let mut out = DMatrix::zeros(n, n);
        out.view_mut((0, 0), (nf, nf)).copy_from(&sff);
        out.view_mut((0, nf), (nf, ns)).copy_from(&sfs);
        out.view_mut((nf, 0), (ns, nf)).copy_from(&sfs.transpose());
        out.view_mut((nf, nf), (ns, ns)).copy_from(&sss);
        out
    }
}
