//! The sparse normal equations `H δ = −g` of a linearised factor graph, on faer.
//!
//! Built once per graph structure: variables are ordered by AMD on the *block* pattern
//! (one node per variable), the scalar lower-triangular CSC pattern of `H` is laid out in that
//! order, and every factor learns where its Hessian blocks live in the value array. Each
//! linearisation then writes values straight into that fixed pattern. faer's symbolic analysis
//! lays out a supernodal `L` once; our own left-looking supernodal numeric factorisation and
//! triangular solves (`Supernodes`) fill and use that layout every iteration with preallocated
//! buffers; the marginals read the same factor through faer's supernodal forward solve.

use crate::error::SolverError;
use crate::factor::{Factor, Linearization, Measurement};
use crate::geometry::{Pose2, right_jacobian_inv_sc, sin_cos_unless_small, wrap_angle};
use crate::graph::UnionFind;
use crate::key::Key;
use crate::noise::RobustKernel;
use crate::values::{Values, Variable};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky, supernodal::SupernodalLltRef,
};
use faer::sparse::linalg::{SupernodalThreshold, amd};
use faer::{Accum, Conj, MatMut, MatRef, Par, Side};
use nalgebra::{DMatrix, Matrix3, Vector3};
use std::collections::BTreeMap;

pub(crate) const NONE: u32 = u32::MAX;

/// Where one Hessian block lives: for each of its (up to 3) columns, the index in the CSC value
/// array of its first row.
type BlockBase = [u32; 3];

// `new`, `try_extend`, `num_factors`, `gather`, `scatter` and the block-pair index serve
// structure-caching callers (the incremental solver); the batch optimisers use `new_checked`.
#[allow(dead_code)]
pub(crate) struct LinearSystem {
    /// Keys in elimination order.
    pub keys: Vec<Key>,
    pub dims: Vec<usize>,
    pub offsets: Vec<usize>,
    pub index: BTreeMap<Key, usize>,
    /// Scalar dimension.
    pub n: usize,
    /// Per factor: variable indices (second = NONE for unary).
    pub fvars: Vec<[u32; 2]>,
    /// Per factor: block ids of (diag a, diag b, off-diagonal).
    fslots: Vec<[u32; 3]>,
    /// Per factor: `(cos, sin)` of the measured heading (SE(2) measurements; `(1, 0)` otherwise).
    fcs: Vec<[f64; 2]>,
    blocks: Vec<BlockBase>,
    /// Later neighbours of each variable (elimination order), CSR: `lower_idx[lower_ptr[v]..
    /// lower_ptr[v + 1]]`, sorted. The off-diagonal block of `(v, lower_idx[p])` has block id
    /// `diag_block[v] + 1 + (p − lower_ptr[v])`.
    lower_ptr: Vec<u32>,
    lower_idx: Vec<u32>,
    diag_block: Vec<u32>,
    /// Per value of the `Values` the system was built from (key order): the variable's index in
    /// elimination order, or NONE when no factor touches it (see [`LinearSystem::values_from`]).
    value_var: Vec<u32>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    diag_pos: Vec<usize>,
    scalar_var: Vec<u32>,
    symbolic: SymbolicCholesky<usize>,
    /// Our numeric factorisation's view of faer's supernodal structure.
    sn: Supernodes,
    /// Hessian values (lower CSC), gradient `g = Jᵀ r`, L values.
    pub h: Vec<f64>,
    pub g: Vec<f64>,
    l_vals: Vec<f64>,
}

fn la(e: impl std::fmt::Debug) -> SolverError {
    SolverError::LinearAlgebra(format!("{e:?}"))
}

/// `(cos, sin)` of a factor's measured heading.
fn measurement_cs(f: &Factor) -> [f64; 2] {
    match &f.measurement {
        Measurement::PriorPose2(m) | Measurement::BetweenPose2(m) => {
            let (s, c) = m.theta.sin_cos();
            [c, s]
        }
        _ => [1.0, 0.0],
    }
}

/// The variables `factors` touch, numbered by first appearance.
struct Touched {
    keys0: Vec<Key>,
    state0: Vec<Variable>,
    /// Per factor: variable ids (second NONE for unary).
    fv0: Vec<[u32; 2]>,
    /// Per value (key order): variable id or NONE.
    value_var0: Vec<u32>,
}

/// One pass over `factors`: every key must be in `values` ([`SolverError::MissingVariable`]);
/// with `check_types`, of the factor's variable type ([`SolverError::WrongVariableType`]), in
/// the order [`FactorGraph::check`](crate::FactorGraph::check) reports them. Keys are found by
/// binary search in the key-ordered value list (no map lookups).
fn touched(factors: &[Factor], values: &Values, check_types: bool) -> Result<Touched, SolverError> {
    let mut vkeys: Vec<Key> = Vec::with_capacity(values.len());
    let mut vvals: Vec<Variable> = Vec::with_capacity(values.len());
    for (k, v) in values.iter() {
        vkeys.push(k);
        vvals.push(*v);
    }
    let mut value_var0 = vec![NONE; vkeys.len()];
    let mut keys0: Vec<Key> = Vec::new();
    let mut state0: Vec<Variable> = Vec::new();
    let mut fv0: Vec<[u32; 2]> = Vec::with_capacity(factors.len());
    for (fi, f) in factors.iter().enumerate() {
        let mut v = [NONE; 2];
        let types = f.measurement.var_types();
        for (s, k) in f.keys().iter().enumerate() {
            let Ok(vi) = vkeys.binary_search(k) else {
                return Err(SolverError::MissingVariable {
                    factor: fi,
                    key: *k,
                });
            };
            let val = &vvals[vi];
            if check_types && val.dim() != types[s].dim() {
                return Err(SolverError::WrongVariableType {
                    factor: fi,
                    key: *k,
                    expected: types[s].name(),
                    found: val.type_name(),
                });
            }
            if value_var0[vi] == NONE {
                value_var0[vi] = keys0.len() as u32;
                keys0.push(*k);
                state0.push(*val);
            }
            v[s] = value_var0[vi];
        }
        fv0.push(v);
    }
    Ok(Touched {
        keys0,
        state0,
        fv0,
        value_var0,
    })
}

/// [`FactorGraph::check_anchored`](crate::FactorGraph::check_anchored) on variable ids numbered
/// by first appearance: the first key (in that order) whose component has no unary factor.
fn check_anchored(t: &Touched) -> Result<(), SolverError> {
    let nv = t.keys0.len();
    let mut uf = UnionFind::new(nv);
    for v in &t.fv0 {
        if v[1] != NONE {
            uf.union(v[0] as usize, v[1] as usize);
        }
    }
    let mut anchored = vec![false; nv];
    for v in &t.fv0 {
        if v[1] == NONE {
            let r = uf.find(v[0] as usize);
            anchored[r] = true;
        }
    }
    for i in 0..nv {
        let r = uf.find(i);
        if !anchored[r] {
            return Err(SolverError::Unanchored { key: t.keys0[i] });
        }
    }
    Ok(())
}

/// CSR adjacency of the variable graph including the diagonal, each row sorted and deduplicated.
fn block_adjacency(nv: usize, fv0: &[[u32; 2]]) -> (Vec<usize>, Vec<usize>) {
    let mut ptr = vec![0usize; nv + 1];
    for i in 0..nv {
        ptr[i + 1] = 1;
    }
    for v in fv0 {
        if v[1] != NONE {
            ptr[v[0] as usize + 1] += 1;
            ptr[v[1] as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        ptr[i + 1] += ptr[i];
    }
    let mut idx = vec![0usize; ptr[nv]];
    let mut next: Vec<usize> = ptr[..nv].to_vec();
    for (i, nx) in next.iter_mut().enumerate() {
        idx[*nx] = i;
        *nx += 1;
    }
    for v in fv0 {
        if v[1] != NONE {
            let (a, b) = (v[0] as usize, v[1] as usize);
            idx[next[a]] = b;
            next[a] += 1;
            idx[next[b]] = a;
            next[b] += 1;
        }
    }
    // sort and dedup each row, compacting in place
    let mut out = 0usize;
    let mut start = 0usize;
    for i in 0..nv {
        let end = ptr[i + 1];
        idx[start..end].sort_unstable();
        let row_start = out;
        for p in start..end {
            let x = idx[p];
            if out == row_start || idx[out - 1] != x {
                idx[out] = x;
                out += 1;
            }
        }
        start = end;
        ptr[i + 1] = out;
    }
    idx.truncate(out);
    (ptr, idx)
}

#[allow(dead_code)]
impl LinearSystem {
    /// Builds the structure for `factors` over `values` (checked by the caller). Variables are
    /// those the factors touch.
    pub fn new(factors: &[Factor], values: &Values) -> Result<LinearSystem, SolverError> {
        let t = touched(factors, values, false)?;
        Ok(Self::from_touched(factors, &t)?.0)
    }

    /// Checks `factors` against `values` as [`FactorGraph::check`](crate::FactorGraph::check)
    /// then [`FactorGraph::check_anchored`](crate::FactorGraph::check_anchored) would (same
    /// errors, same order) in one pass, builds the structure and returns it with the state
    /// (variables in elimination order).
    pub fn new_checked(
        factors: &[Factor],
        values: &Values,
    ) -> Result<(LinearSystem, Vec<Variable>), SolverError> {
        let t = touched(factors, values, true)?;
        check_anchored(&t)?;
        let (sys, inv) = Self::from_touched(factors, &t)?;
        let mut state = t.state0.clone();
        for (i, v) in t.state0.iter().enumerate() {
            state[inv[i]] = *v;
        }
        Ok((sys, state))
    }

    /// The structure, and the elimination index of each variable (first-appearance id).
    fn from_touched(
        factors: &[Factor],
        t: &Touched,
    ) -> Result<(LinearSystem, Vec<usize>), SolverError> {
        let nv = t.keys0.len();
        let (bcol, brow) = block_adjacency(nv, &t.fv0);
        // AMD on the block pattern
        let mut fwd = vec![0usize; nv];
        let mut inv = vec![0usize; nv];
        if nv > 0 {
            let sym = SymbolicSparseColMatRef::new_checked(nv, nv, &bcol, None, &brow);
            let mut mem =
                MemBuffer::try_new(amd::order_scratch::<usize>(nv, brow.len())).map_err(la)?;
            amd::order(
                &mut fwd,
                &mut inv,
                sym,
                amd::Control::default(),
                MemStack::new(&mut mem),
            )
            .map_err(la)?;
        }
        let sys = Self::with_order(factors, t, &bcol, &brow, &fwd, &inv)?;
        Ok((sys, inv))
    }

    #[allow(clippy::needless_range_loop)]
    fn with_order(
        factors: &[Factor],
        t: &Touched,
        bcol: &[usize],
        brow: &[usize],
        fwd: &[usize],
        inv: &[usize],
    ) -> Result<LinearSystem, SolverError> {
        let nv = t.keys0.len();
        let keys: Vec<Key> = fwd.iter().map(|&o| t.keys0[o]).collect();
        let dims: Vec<usize> = fwd.iter().map(|&o| t.state0[o].dim()).collect();
        let mut offsets = Vec::with_capacity(nv + 1);
        let mut n = 0usize;
        for d in &dims {
            offsets.push(n);
            n += d;
        }
        offsets.push(n);
        // later neighbours of each variable in elimination order (CSR, sorted)
        let mut lower_ptr = vec![0u32; nv + 1];
        for old in 0..nv {
            let p = inv[old];
            for &u in &brow[bcol[old]..bcol[old + 1]] {
                if inv[u] > p {
                    lower_ptr[p + 1] += 1;
                }
            }
        }
        for i in 0..nv {
            lower_ptr[i + 1] += lower_ptr[i];
        }
        let mut lower_idx = vec![0u32; lower_ptr[nv] as usize];
        {
            let mut next: Vec<u32> = lower_ptr[..nv].to_vec();
            for old in 0..nv {
                let p = inv[old];
                for &u in &brow[bcol[old]..bcol[old + 1]] {
                    let pu = inv[u];
                    if pu > p {
                        lower_idx[next[p] as usize] = pu as u32;
                        next[p] += 1;
                    }
                }
            }
            for v in 0..nv {
                lower_idx[lower_ptr[v] as usize..lower_ptr[v + 1] as usize].sort_unstable();
            }
        }
        // scalar CSC (lower) and block bases
        let mut nnz = 0usize;
        for v in 0..nv {
            let dv = dims[v];
            let mut below = 0usize;
            for &u in &lower_idx[lower_ptr[v] as usize..lower_ptr[v + 1] as usize] {
                below += dims[u as usize];
            }
            nnz += dv * (dv + 1) / 2 + dv * below;
        }
        if nnz > u32::MAX as usize {
            return Err(SolverError::LinearAlgebra("too many non-zeros".into()));
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(nnz);
        let mut diag_pos = Vec::with_capacity(n);
        let mut scalar_var = Vec::with_capacity(n);
        let mut diag_block = vec![0u32; nv];
        let mut blocks: Vec<BlockBase> = Vec::with_capacity(nv + lower_idx.len());
        col_ptr.push(0usize);
        for v in 0..nv {
            let dv = dims[v];
            let ov = offsets[v];
            let lo = lower_ptr[v] as usize;
            let hi = lower_ptr[v + 1] as usize;
            diag_block[v] = blocks.len() as u32;
            blocks.push([0u32; 3]);
            blocks.extend(std::iter::repeat_n([0u32; 3], hi - lo));
            let b0 = diag_block[v] as usize;
            for q in 0..dv {
                let c = ov + q;
                scalar_var.push(v as u32);
                let start = row_idx.len();
                diag_pos.push(start);
                blocks[b0][q] = start as u32;
                row_idx.extend(c..ov + dv);
                for (bi, &u) in lower_idx[lo..hi].iter().enumerate() {
                    let u = u as usize;
                    blocks[b0 + 1 + bi][q] = row_idx.len() as u32;
                    row_idx.extend(offsets[u]..offsets[u] + dims[u]);
                }
                col_ptr.push(row_idx.len());
            }
        }
        // factor slots
        let mut fvars = Vec::with_capacity(factors.len());
        let mut fslots = Vec::with_capacity(factors.len());
        for v in &t.fv0 {
            let a = inv[v[0] as usize];
            if v[1] == NONE {
                fvars.push([a as u32, NONE]);
                fslots.push([diag_block[a], NONE, NONE]);
            } else {
                let b = inv[v[1] as usize];
                let off = off_block(&lower_ptr, &lower_idx, &diag_block, a, b)
                    .ok_or_else(|| SolverError::LinearAlgebra("pattern".into()))?;
                fvars.push([a as u32, b as u32]);
                fslots.push([diag_block[a], diag_block[b], off]);
            }
        }
        let fcs: Vec<[f64; 2]> = factors.iter().map(measurement_cs).collect();
        let value_var: Vec<u32> = t
            .value_var0
            .iter()
            .map(|&o| {
                if o == NONE {
                    NONE
                } else {
                    inv[o as usize] as u32
                }
            })
            .collect();
        // key order = value order: a sorted sequence, which BTreeMap bulk-builds
        let index: BTreeMap<Key, usize> = t
            .value_var0
            .iter()
            .filter(|&&o| o != NONE)
            .map(|&o| (t.keys0[o as usize], inv[o as usize]))
            .collect();
        // symbolic Cholesky (identity ordering: the variables are already AMD-ordered). With the
        // identity ordering faer's symbolic analysis reads its input as the *upper* triangle, so
        // it gets the transpose of our lower pattern; the numeric factorisation takes the lower.
        let (ucol, urow) = transpose_pattern(n, &col_ptr, &row_idx);
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &ucol, None, &urow);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                supernodal_params: faer::sparse::linalg::SymbolicSupernodalParams {
                    relax: Some(SUPERNODE_RELAX),
                },
                ..Default::default()
            },
        )
        .map_err(la)?;
        let lv = symbolic.len_val();
        let sn = Supernodes::new(&symbolic, n, &col_ptr, &row_idx)?;
        Ok(LinearSystem {
            keys,
            dims,
            offsets,
            index,
            n,
            fvars,
            fslots,
            fcs,
            blocks,
            lower_ptr,
            lower_idx,
            diag_block,
            value_var,
            col_ptr,
            row_idx,
            diag_pos,
            scalar_var,
            symbolic,
            sn,
            h: vec![0.0; nnz],
            g: vec![0.0; n],
            l_vals: vec![0.0; lv],
        })
    }

    /// Registers factors appended to the graph whose variables and variable pairs are already in
    /// the structure (the symbolic analysis stays valid). Returns false, registering nothing,
    /// when one of them needs a new variable or pair (the caller then rebuilds).
    pub fn try_extend(&mut self, new: &[Factor]) -> bool {
        let mut fv = Vec::with_capacity(new.len());
        let mut fs = Vec::with_capacity(new.len());
        for f in new {
            let k = f.keys();
            let Some(&a) = self.index.get(&k[0]) else {
                return false;
            };
            if k.len() == 1 {
                fv.push([a as u32, NONE]);
                fs.push([self.diag_block[a], NONE, NONE]);
                continue;
            }
            let Some(&b) = self.index.get(&k[1]) else {
                return false;
            };
            let Some(off) = off_block(&self.lower_ptr, &self.lower_idx, &self.diag_block, a, b)
            else {
                return false;
            };
            fv.push([a as u32, b as u32]);
            fs.push([self.diag_block[a], self.diag_block[b], off]);
        }
        self.fvars.extend(fv);
        self.fslots.extend(fs);
        self.fcs.extend(new.iter().map(measurement_cs));
        true
    }
    /// Number of factors registered.
    pub fn num_factors(&self) -> usize {
        self.fvars.len()
    }

    /// The state vector (variables in elimination order) taken from `values`.
    pub fn gather(&self, values: &Values) -> Vec<Variable> {
        self.keys
            .iter()
            .map(|k| {
                *values
                    .get(*k)
                    .unwrap_or(&Variable::Point2 { x: 0.0, y: 0.0 })
            })
            .collect()
    }

    /// `values` (the very `Values` the system was built from) with the variables the factors
    /// touch replaced by `state`: one ordered pass, no per-key map updates.
    pub fn values_from(&self, values: &Values, state: &[Variable]) -> Values {
        debug_assert_eq!(values.len(), self.value_var.len());
        Values::from_sorted_pairs(
            values
                .iter()
                .zip(&self.value_var)
                .map(|((k, v), &e)| (k, if e == NONE { *v } else { state[e as usize] })),
        )
    }

    /// Writes the state back into `values`.
    pub fn scatter(&self, state: &[Variable], values: &mut Values) {
        for (k, v) in self.keys.iter().zip(state) {
            values.set(*k, *v);
        }
    }

    fn vars<'a>(&self, state: &'a [Variable], fi: usize) -> (&'a Variable, &'a Variable) {
        let v = self.fvars[fi];
        let a = &state[v[0] as usize];
        let b = if v[1] == NONE {
            a
        } else {
            &state[v[1] as usize]
        };
        (a, b)
    }

    /// Total error of `factors` at `state`.
    pub fn error(&self, factors: &[Factor], state: &[Variable]) -> f64 {
        let cs = heading_cs(state);
        let mut e = 0.0;
        for (fi, f) in factors.iter().enumerate() {
            let v = self.fvars[fi];
            e += match pose_residual(f, self.fcs[fi], state, &cs, v) {
                Some(r) => {
                    let w = f.noise.sqrt_information() * r.xi;
                    f.robust.loss(w.norm())
                }
                None => {
                    let (a, b) = self.vars(state, fi);
                    f.error(a, b)
                }
            };
        }
        e
    }

    /// Each factor's error at `state` (`0.5 ‖R r‖²`, or `ρ(‖R r‖)` when robust), in order.
    pub fn factor_errors(&self, factors: &[Factor], state: &[Variable]) -> Vec<f64> {
        let cs = heading_cs(state);
        factors
            .iter()
            .enumerate()
            .map(|(fi, f)| {
                let v = self.fvars[fi];
                match pose_residual(f, self.fcs[fi], state, &cs, v) {
                    Some(r) => {
                        let w = f.noise.sqrt_information() * r.xi;
                        f.robust.loss(w.norm())
                    }
                    None => {
                        let (a, b) = self.vars(state, fi);
                        f.error(a, b)
                    }
                }
            })
            .collect()
    }

    /// Linearises every factor at `state`, filling `h` (lower CSC) and `g = Jᵀ r`. Returns the
    /// error at `state`.
    pub fn linearize(&mut self, factors: &[Factor], state: &[Variable]) -> f64 {
        self.h.iter_mut().for_each(|x| *x = 0.0);
        self.g.iter_mut().for_each(|x| *x = 0.0);
        let cs = heading_cs(state);
        let mut err = 0.0;
        for (fi, f) in factors.iter().enumerate() {
            let v = self.fvars[fi];
            let a = v[0] as usize;
            let (lin, e) = match pose_linearization(f, self.fcs[fi], state, &cs, v) {
                Some(x) => x,
                None => {
                    let (va, vb) = self.vars(state, fi);
                    f.linearize_whitened(va, vb)
                }
            };
            err += e;
            let slots = self.fslots[fi];
            let ja = &lin.j[0];
            let da = self.dims[a];
            add_diag(
                &mut self.h,
                &self.blocks[slots[0] as usize],
                &ja.tr_mul(ja),
                da,
            );
            let ga = ja.tr_mul(&lin.r);
            let oa = self.offsets[a];
            for p in 0..da {
                self.g[oa + p] += ga[p];
            }
            if v[1] != NONE {
                let b = v[1] as usize;
                let jb = &lin.j[1];
                let db = self.dims[b];
                add_diag(
                    &mut self.h,
                    &self.blocks[slots[1] as usize],
                    &jb.tr_mul(jb),
                    db,
                );
                let gb = jb.tr_mul(&lin.r);
                let ob = self.offsets[b];
                for p in 0..db {
                    self.g[ob + p] += gb[p];
                }
                let base = &self.blocks[slots[2] as usize];
                if a > b {
                    // rows a, columns b: Ja^T Jb
                    add_off(&mut self.h, base, &ja.tr_mul(jb), da, db);
                } else {
                    add_off(&mut self.h, base, &jb.tr_mul(ja), db, da);
                }
            }
        }
        err
    }

    fn pivot_key(&self, index: usize) -> Key {
        let i = match self.symbolic.perm() {
            Some(p) => p.arrays().0[index.min(self.n - 1)],
            None => index,
        };
        self.keys[self.scalar_var[i.min(self.n - 1)] as usize]
    }

    /// Factorises `H + λ D` where `D` is the identity (`diagonal = false`) or `diag(H)` clamped to
    /// `[min_diag, max_diag]` (`diagonal = true`). `lambda = 0` factorises `H` itself.
    pub fn factorize(
        &mut self,
        lambda: f64,
        diagonal: bool,
        min_diag: f64,
        max_diag: f64,
    ) -> Result<(), SolverError> {
        if self.n == 0 {
            return Ok(());
        }
        let damp = if lambda > 0.0 {
            Some(Damping {
                lambda,
                diagonal,
                min_diag,
                max_diag,
            })
        } else {
            None
        };
        match self.sn.factorize(&self.h, damp, &mut self.l_vals) {
            Ok(()) => Ok(()),
            Err(index) => Err(SolverError::Singular {
                key: self.pivot_key(index),
            }),
        }
    }

    /// Solves `(H + λD) δ = −g` with the last factorisation; returns δ.
    pub fn solve(&mut self) -> Vec<f64> {
        let mut x: Vec<f64> = self.g.iter().map(|v| -v).collect();
        if self.n == 0 {
            return x;
        }
        self.sn.solve_in_place(&self.l_vals, &mut x);
        x
    }

    /// `δᵀ H δ` with the undamped `H`.
    pub fn quad(&self, d: &[f64]) -> f64 {
        let mut s = 0.0;
        for j in 0..self.n {
            let dj = d[j];
            let (lo, hi) = (self.col_ptr[j], self.col_ptr[j + 1]);
            // first entry is the diagonal
            s += self.h[lo] * dj * dj;
            let mut acc = 0.0;
            for p in lo + 1..hi {
                acc += self.h[p] * d[self.row_idx[p]];
            }
            s += 2.0 * dj * acc;
        }
        s
    }

    /// Retracts `state` by δ.
    pub fn retract(&self, state: &[Variable], d: &[f64]) -> Vec<Variable> {
        state
            .iter()
            .enumerate()
            .map(|(i, v)| v.retract(&d[self.offsets[i]..self.offsets[i] + self.dims[i]]))
            .collect()
    }

    /// Joint covariance of `vars` (elimination indices) from the last factorisation, which must
    /// be of the undamped `H`: `Σ = Yᵀ Y` with `Y = L⁻¹ P E` (one forward solve per column).
    pub fn covariance(&self, vars: &[usize]) -> Result<DMatrix<f64>, SolverError> {
        let cols: Vec<usize> = vars
            .iter()
            .flat_map(|&v| self.offsets[v]..self.offsets[v] + self.dims[v])
            .collect();
        let k = cols.len();
        let n = self.n;
        let mut y = vec![0.0f64; n * k];
        let inv_perm = self.symbolic.perm().map(|p| p.arrays().1);
        for (j, &c) in cols.iter().enumerate() {
            let i = match inv_perm {
                Some(inv) => inv[c],
                None => c,
            };
            y[j * n + i] = 1.0;
        }
        let SymbolicCholeskyRaw::Supernodal(sn) = self.symbolic.raw() else {
            return Err(SolverError::LinearAlgebra(
                "expected a supernodal factor".into(),
            ));
        };
        let lref = SupernodalLltRef::new(sn, &self.l_vals);
        let req = sn.solve_in_place_scratch::<f64>(k, Par::Seq);
        let mut mem = MemBuffer::try_new(req).map_err(la)?;
        lref.l_solve_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut y, n, k),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        let ym = DMatrix::from_column_slice(n, k, &y);
        Ok(ym.transpose() * ym)
    }
}

impl LinearSystem {
    /// `J H⁻¹ Jᵀ` for a factor on variables `vars` (elimination indices; the second `NONE`
    /// for a unary factor; the factor need not be one of the system's) with whitened Jacobian
    /// blocks `j` and residual dimension `d`, from the last factorisation, which must be of the
    /// undamped `H`: the block of the hat matrix that leave-one-out and addition tests of that
    /// factor need. One forward solve per residual row, restricted to the elimination-tree
    /// paths from the factor's variables to the root (see `Supernodes::path_gram`): far cheaper
    /// than a full solve on large graphs.
    pub fn leverage_of(&mut self, vars: [u32; 2], j: &[Matrix3<f64>; 2], d: usize) -> Matrix3<f64> {
        let n = self.n;
        if n == 0 {
            return Matrix3::zeros();
        }
        if self.sn.work.len() < 3 * n {
            self.sn.work = vec![0.0; 3 * n];
        }
        let inv = self.symbolic.perm().map(|p| p.arrays().1);
        let mut seeds = [usize::MAX; 6];
        for (slot, &v) in vars.iter().enumerate() {
            if v == NONE {
                continue;
            }
            let v = v as usize;
            let (o, dv) = (self.offsets[v], self.dims[v]);
            for c in 0..dv {
                let row = inv.map_or(o + c, |p| p[o + c]);
                for q in 0..d {
                    self.sn.work[q * n + row] = j[slot][(q, c)];
                }
                seeds[3 * slot + c] = row;
            }
        }
        self.sn.path_gram(&self.l_vals, seeds, d)
    }
}

/// faer's supernodal layout of `L` (identity ordering), with what our numeric factorisation
/// precomputes on it. Supernode `s` owns columns `begin[s]..begin[s + 1]` (width `w`); its rows
/// below the diagonal block are `rows[rptr[s]..rptr[s + 1]]` (sorted); its values are a dense
/// column-major `(w + len) × w` block at `vptr[s]` of the value array (the diagonal block on top).
///
/// faer's own `factorize_numeric_llt` on this layout spends most of its time in per-update
/// dispatch for the small blocks SE(2) graphs give (3–40 columns); this left-looking loop does
/// the same arithmetic with plain, auto-vectorised loops and index maps computed once.
struct Supernodes {
    begin: Vec<usize>,
    rptr: Vec<usize>,
    rows: Vec<usize>,
    vptr: Vec<usize>,
    /// Updates into supernode `s`: `upd[uptr[s]..uptr[s + 1]]` = (descendant `d`, first index in
    /// `d`'s row pattern that falls in `s`, how many of `d`'s rows fall in `s`'s columns).
    uptr: Vec<usize>,
    upd: Vec<[u32; 3]>,
    /// Position in the value array of each entry of the lower CSC of `H`; supernode `s`'s
    /// columns are the entries `a_ptr[s]..a_ptr[s + 1]`.
    a_to_l: Vec<u32>,
    a_ptr: Vec<usize>,
    /// Scratch: dense update block, relative row map, global→local rows.
    tmp: Vec<f64>,
    rowmap: Vec<u32>,
    g2l: Vec<u32>,
    /// Scratch of faer's dense Cholesky (wide supernodes).
    mem: MemBuffer,
    /// Supernode of each column, and each supernode's parent in the supernodal elimination tree
    /// (the supernode of its first row below the diagonal block; `NONE` for a root).
    sup_of: Vec<u32>,
    parent: Vec<u32>,
    /// Scratch of [`Supernodes::path_gram`]: up to three dense columns (zero between calls), the
    /// supernodes of the current path, and a visit stamp per supernode.
    work: Vec<f64>,
    path: Vec<u32>,
    mark: Vec<u32>,
    stamp: u32,
}

/// Levenberg-Marquardt damping `λ D` added to `H`'s diagonal while it is factorised (see
/// [`LinearSystem::factorize`]).
#[derive(Clone, Copy)]
struct Damping {
    lambda: f64,
    diagonal: bool,
    min_diag: f64,
    max_diag: f64,
}

/// Supernode amalgamation for faer's symbolic analysis: `(n, z)` merges two adjacent supernodes
/// of `n` columns in all when the merged block has a fraction `z` of explicit zeros or less.
/// Looser than faer's default `[(4, 1.0), (16, 0.8), (48, 0.1), (∞, 0.05)]`: with our numeric
/// loop, M3500 factorises in ≈ 1.8 ms instead of ≈ 2.8 ms and INTEL in 0.61 instead of 0.89 ms
/// (city10000 and FR079 within noise), `examples/profile.rs`, best of 30.
const SUPERNODE_RELAX: &[(usize, f64)] = &[(8, 1.0), (32, 0.5), (usize::MAX, 0.05)];

/// Descendant updates of at least this many multiply-adds (`cols × rows × mid`) go through
/// faer's dense `matmul`; smaller ones through a plain loop (faer's per-call overhead dominates
/// there). Tuned on M3500 / city10000 with `examples/profile.rs`.
const DENSE_UPDATE_FLOPS: usize = 4096;
/// Supernodes at least this wide are factorised with faer's blocked dense Cholesky and
/// triangular solve; narrower ones with a plain right-looking panel loop.
const DENSE_PANEL_WIDTH: usize = 32;

impl Supernodes {
    fn new(
        symbolic: &SymbolicCholesky<usize>,
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
    ) -> Result<Supernodes, SolverError> {
        let SymbolicCholeskyRaw::Supernodal(sym) = symbolic.raw() else {
            return Err(SolverError::LinearAlgebra(
                "expected a supernodal factor".into(),
            ));
        };
        let ns = sym.n_supernodes();
        let mut begin: Vec<usize> = sym.supernode_begin().to_vec();
        begin.push(n);
        let rptr = sym.col_ptr_for_row_idx().to_vec();
        let rows = sym.row_idx().to_vec();
        let vptr = sym.col_ptr_for_val().to_vec();
        if vptr.last().copied().unwrap_or(0) > u32::MAX as usize {
            return Err(SolverError::LinearAlgebra("factor too large".into()));
        }
        let mut sup_of = vec![0u32; n];
        for s in 0..ns {
            sup_of[begin[s]..begin[s + 1]].fill(s as u32);
        }
        // updates: runs of each descendant's pattern that fall in one supernode
        let mut count = vec![0usize; ns + 1];
        let mut runs: Vec<(u32, u32, u32, u32)> = Vec::new(); // (s, d, start, len)
        let mut max_tmp = 0usize;
        for d in 0..ns {
            let pat = &rows[rptr[d]..rptr[d + 1]];
            let mut i = 0;
            while i < pat.len() {
                let s = sup_of[pat[i]];
                let mut j = i + 1;
                while j < pat.len() && sup_of[pat[j]] == s {
                    j += 1;
                }
                runs.push((s, d as u32, i as u32, (j - i) as u32));
                count[s as usize + 1] += 1;
                max_tmp = max_tmp.max((pat.len() - i) * (j - i));
                i = j;
            }
        }
        for s in 0..ns {
            count[s + 1] += count[s];
        }
        let uptr = count.clone();
        let mut next = count;
        let mut upd = vec![[0u32; 3]; runs.len()];
        for &(s, d, st, len) in &runs {
            upd[next[s as usize]] = [d, st, len];
            next[s as usize] += 1;
        }
        // where each entry of H's lower CSC lands in L's values
        let mut g2l = vec![u32::MAX; n];
        let mut a_to_l = vec![0u32; row_idx.len()];
        let mut max_rows = 0usize;
        for s in 0..ns {
            let (b, e) = (begin[s], begin[s + 1]);
            let w = e - b;
            let pat = &rows[rptr[s]..rptr[s + 1]];
            let nr = w + pat.len();
            max_rows = max_rows.max(nr);
            for (i, &r) in pat.iter().enumerate() {
                g2l[r] = (w + i) as u32;
            }
            for j in b..e {
                for p in col_ptr[j]..col_ptr[j + 1] {
                    let i = row_idx[p];
                    let local = if i < e {
                        i - b
                    } else if g2l[i] != u32::MAX {
                        g2l[i] as usize
                    } else {
                        return Err(SolverError::LinearAlgebra(
                            "entry outside the symbolic pattern".into(),
                        ));
                    };
                    a_to_l[p] = (vptr[s] + (j - b) * nr + local) as u32;
                }
            }
            for &r in pat {
                g2l[r] = u32::MAX;
            }
        }
        let mut max_w = 0usize;
        for s in 0..ns {
            max_w = max_w.max(begin[s + 1] - begin[s]);
        }
        let mem = MemBuffer::try_new(
            faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
                max_w,
                Par::Seq,
                Default::default(),
            ),
        )
        .map_err(la)?;
        let a_ptr: Vec<usize> = begin.iter().map(|&c| col_ptr[c]).collect();
        let parent: Vec<u32> = (0..ns)
            .map(|s| {
                if rptr[s] < rptr[s + 1] {
                    sup_of[rows[rptr[s]]]
                } else {
                    NONE
                }
            })
            .collect();
        Ok(Supernodes {
            sup_of,
            parent,
            work: Vec::new(),
            path: Vec::new(),
            mark: vec![0; ns],
            stamp: 0,
            a_ptr,
            mem,
            begin,
            rptr,
            rows,
            vptr,
            uptr,
            upd,
            a_to_l,
            tmp: vec![0.0; max_tmp.max(max_rows)],
            rowmap: vec![0; max_rows],
            g2l,
        })
    }

    /// `L Lᵀ = A` for `A`'s lower CSC values `a` (same pattern as at construction) into `l`.
    /// `Err(column)` at the first non-positive or non-finite pivot.
    ///
    /// The loops are compiled three times (AVX-512, AVX2, baseline x86-64 / other targets) and
    /// picked at run time, as faer does for its own kernels. The arithmetic is element-wise (no
    /// reassociation, no fused multiply-add), so every variant gives the same bits.
    fn factorize(&mut self, a: &[f64], damp: Option<Damping>, l: &mut [f64]) -> Result<(), usize> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the enabled feature (checked just above).
                return unsafe { self.factorize_avx512(a, damp, l) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                return unsafe { self.factorize_avx2(a, damp, l) };
            }
        }
        self.factorize_impl(a, damp, l)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn factorize_avx512(
        &mut self,
        a: &[f64],
        damp: Option<Damping>,
        l: &mut [f64],
    ) -> Result<(), usize> {
        self.factorize_impl(a, damp, l)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn factorize_avx2(
        &mut self,
        a: &[f64],
        damp: Option<Damping>,
        l: &mut [f64],
    ) -> Result<(), usize> {
        self.factorize_impl(a, damp, l)
    }

    #[inline(always)]
    fn factorize_impl(
        &mut self,
        a: &[f64],
        damp: Option<Damping>,
        l: &mut [f64],
    ) -> Result<(), usize> {
        let ns = self.begin.len() - 1;
        for s in 0..ns {
            let (b, e) = (self.begin[s], self.begin[s + 1]);
            let w = e - b;
            let pat = &self.rows[self.rptr[s]..self.rptr[s + 1]];
            let nr = w + pat.len();
            for (i, &r) in pat.iter().enumerate() {
                self.g2l[r] = (w + i) as u32;
            }
            // this supernode's block: zero, then A's columns b..e (positions found once)
            let v0 = self.vptr[s];
            l[v0..v0 + nr * w].fill(0.0);
            for p in self.a_ptr[s]..self.a_ptr[s + 1] {
                l[self.a_to_l[p] as usize] += a[p];
            }
            if let Some(dm) = damp {
                // the diagonal holds H_kk alone at this point
                for k in 0..w {
                    let x = &mut l[v0 + k * nr + k];
                    let d = if dm.diagonal {
                        x.clamp(dm.min_diag, dm.max_diag)
                    } else {
                        1.0
                    };
                    *x += dm.lambda * d;
                }
            }
            let (head, tail) = l.split_at_mut(v0);
            let ls = &mut tail[..nr * w];
            for &[d, st, mid] in &self.upd[self.uptr[s]..self.uptr[s + 1]] {
                let (d, st, mid) = (d as usize, st as usize, mid as usize);
                let dw = self.begin[d + 1] - self.begin[d];
                let dpat = &self.rows[self.rptr[d]..self.rptr[d + 1]];
                let dnr = dw + dpat.len();
                let ld = &head[self.vptr[d]..self.vptr[d] + dnr * dw];
                let m = dpat.len() - st;
                for i in 0..m {
                    let r = dpat[st + i];
                    self.rowmap[i] = if i < mid { (r - b) as u32 } else { self.g2l[r] };
                }
                // T = L_d[rows st.., :] · L_d[rows st..st+mid, :]ᵀ (lower trapezoid), m × mid
                let t = &mut self.tmp[..m * mid];
                if dw * mid * m >= DENSE_UPDATE_FLOPS {
                    let rows =
                        MatRef::from_column_major_slice_with_stride(&ld[dw + st..], m, dw, dnr);
                    let (top, _) = rows.split_at_row(mid);
                    faer::linalg::matmul::matmul(
                        MatMut::from_column_major_slice_mut(t, m, mid),
                        Accum::Replace,
                        rows,
                        top.transpose(),
                        1.0,
                        Par::Seq,
                    );
                } else {
                    t.fill(0.0);
                    for p in 0..dw {
                        let col = &ld[p * dnr + dw + st..p * dnr + dnr];
                        for j in 0..mid {
                            let aj = col[j];
                            let tj = &mut t[j * m + j..(j + 1) * m];
                            for (x, &y) in tj.iter_mut().zip(&col[j..]) {
                                *x += y * aj;
                            }
                        }
                    }
                }
                for j in 0..mid {
                    let cj = self.rowmap[j] as usize * nr;
                    let tj = &t[j * m..(j + 1) * m];
                    for i in j..m {
                        ls[cj + self.rowmap[i] as usize] -= tj[i];
                    }
                }
            }
            if w >= DENSE_PANEL_WIDTH {
                // wide supernode: faer's blocked dense Cholesky and triangular solve
                let panel = MatMut::from_column_major_slice_mut(ls, nr, w);
                let (mut top, bot) = panel.split_at_row_mut(w);
                let res = faer::linalg::cholesky::llt::factor::cholesky_in_place(
                    top.rb_mut(),
                    Default::default(),
                    Par::Seq,
                    MemStack::new(&mut self.mem),
                    Default::default(),
                );
                if let Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot {
                    index,
                }) = res
                {
                    return Err(b + index);
                }
                for k in 0..w {
                    if !top[(k, k)].is_finite() {
                        return Err(b + k);
                    }
                }
                faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                    top.rb(),
                    bot.transpose_mut(),
                    Par::Seq,
                );
            } else {
                // dense panel: Cholesky of the diagonal block and L_bot = A_bot L_top⁻ᵀ together
                for k in 0..w {
                    let piv = ls[k * nr + k];
                    if !(piv > 0.0 && piv.is_finite()) {
                        return Err(b + k);
                    }
                    let dk = piv.sqrt();
                    let (left, right) = ls.split_at_mut((k + 1) * nr);
                    let colk = &mut left[k * nr..];
                    colk[k] = dk;
                    let inv = 1.0 / dk;
                    for x in &mut colk[k + 1..] {
                        *x *= inv;
                    }
                    for j in k + 1..w {
                        let a = colk[j];
                        let cj = &mut right[(j - k - 1) * nr + j..(j - k) * nr];
                        for (x, &y) in cj.iter_mut().zip(&colk[j..]) {
                            *x -= y * a;
                        }
                    }
                }
            }
            for &r in pat {
                self.g2l[r] = u32::MAX;
            }
        }
        Ok(())
    }

    /// `Yᵀ Y` (`d × d`, `d ≤ 3`) for `Y = L⁻¹ B`, where the `d` columns of `B` are in
    /// `self.work` (column `q` at `q n..(q + 1) n`) and non-zero only in columns of the
    /// supernodes of `seeds` (scalar columns; `usize::MAX` = unused). `Y` is non-zero only on
    /// the supernodes on the elimination-tree paths from those to the root, so the forward
    /// solve visits those alone. Leaves `self.work` zero.
    fn path_gram(&mut self, l: &[f64], seeds: [usize; 6], d: usize) -> Matrix3<f64> {
        let n = self.sup_of.len();
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.mark.fill(0);
            self.stamp = 1;
        }
        self.path.clear();
        for c in seeds {
            if c == usize::MAX {
                continue;
            }
            let mut s = self.sup_of[c];
            while s != NONE && self.mark[s as usize] != self.stamp {
                self.mark[s as usize] = self.stamp;
                self.path.push(s);
                s = self.parent[s as usize];
            }
        }
        self.path.sort_unstable();
        let mut out = Matrix3::zeros();
        for &s in &self.path {
            let s = s as usize;
            let (b, e) = (self.begin[s], self.begin[s + 1]);
            let w = e - b;
            let pat = &self.rows[self.rptr[s]..self.rptr[s + 1]];
            let nr = w + pat.len();
            let ls = &l[self.vptr[s]..self.vptr[s] + nr * w];
            for q in 0..d {
                let x = &mut self.work[q * n..(q + 1) * n];
                for k in 0..w {
                    let col = &ls[k * nr..(k + 1) * nr];
                    let xk = x[b + k] / col[k];
                    x[b + k] = xk;
                    for i in k + 1..w {
                        x[b + i] -= col[i] * xk;
                    }
                    if xk != 0.0 {
                        for (&r, &c) in pat.iter().zip(&col[w..]) {
                            x[r] -= c * xk;
                        }
                    }
                }
            }
            for k in b..e {
                for q1 in 0..d {
                    let y1 = self.work[q1 * n + k];
                    for q2 in 0..=q1 {
                        out[(q1, q2)] += y1 * self.work[q2 * n + k];
                    }
                }
            }
            for q in 0..d {
                self.work[q * n + b..q * n + e].fill(0.0);
            }
        }
        for q1 in 0..d {
            for q2 in 0..q1 {
                out[(q2, q1)] = out[(q1, q2)];
            }
        }
        out
    }

    /// Solves `L Lᵀ x = b` in place with the factor values `l` (multiversioned as
    /// [`Supernodes::factorize`]).
    fn solve_in_place(&mut self, l: &[f64], x: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the enabled feature (checked just above).
                return unsafe { self.solve_avx512(l, x) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                return unsafe { self.solve_avx2(l, x) };
            }
        }
        self.solve_impl(l, x)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn solve_avx512(&mut self, l: &[f64], x: &mut [f64]) {
        self.solve_impl(l, x)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_avx2(&mut self, l: &[f64], x: &mut [f64]) {
        self.solve_impl(l, x)
    }

    #[inline(always)]
    fn solve_impl(&mut self, l: &[f64], x: &mut [f64]) {
        let ns = self.begin.len() - 1;
        // rows below each diagonal block are gathered into `t`, updated densely, scattered back
        let t = &mut self.tmp;
        for s in 0..ns {
            let (b, e) = (self.begin[s], self.begin[s + 1]);
            let w = e - b;
            let pat = &self.rows[self.rptr[s]..self.rptr[s + 1]];
            let nb = pat.len();
            let nr = w + nb;
            let ls = &l[self.vptr[s]..self.vptr[s] + nr * w];
            let xs = &mut x[b..e];
            for k in 0..w {
                let col = &ls[k * nr..(k + 1) * nr];
                let xk = xs[k] / col[k];
                xs[k] = xk;
                for (xi, &c) in xs[k + 1..].iter_mut().zip(&col[k + 1..w]) {
                    *xi -= c * xk;
                }
            }
            if nb > 0 {
                let tb = &mut t[..nb];
                tb.fill(0.0);
                for k in 0..w {
                    let xk = x[b + k];
                    for (ti, &c) in tb.iter_mut().zip(&ls[k * nr + w..(k + 1) * nr]) {
                        *ti += c * xk;
                    }
                }
                for (i, &r) in pat.iter().enumerate() {
                    x[r] -= tb[i];
                }
            }
        }
        for s in (0..ns).rev() {
            let (b, e) = (self.begin[s], self.begin[s + 1]);
            let w = e - b;
            let pat = &self.rows[self.rptr[s]..self.rptr[s + 1]];
            let nb = pat.len();
            let nr = w + nb;
            let ls = &l[self.vptr[s]..self.vptr[s] + nr * w];
            let tb = &mut t[..nb];
            for (i, &r) in pat.iter().enumerate() {
                tb[i] = x[r];
            }
            for k in (0..w).rev() {
                let col = &ls[k * nr..(k + 1) * nr];
                let mut acc = x[b + k] - dot(&col[w..], tb);
                for i in k + 1..w {
                    acc -= col[i] * x[b + i];
                }
                x[b + k] = acc / col[k];
            }
        }
    }
}

/// `Σ a_i b_i` with four interleaved partial sums (vectorisable; a fixed order, so the same
/// bits on every machine).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        for l in 0..4 {
            acc[l] += a[4 * c + l] * b[4 * c + l];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for i in 4 * chunks..n {
        s += a[i] * b[i];
    }
    s
}

/// `(cos θ, sin θ)` of every SE(2) variable of `state` (`(1, 0)` for points), so per-factor
/// code needs no trigonometry for the variables.
fn heading_cs(state: &[Variable]) -> Vec<[f64; 2]> {
    state
        .iter()
        .map(|v| match v {
            Variable::Pose2(p) => {
                let (s, c) = p.theta.sin_cos();
                [c, s]
            }
            Variable::Point2 { .. } => [1.0, 0.0],
        })
        .collect()
}

/// The residual of an SE(2) prior or between factor from cached headings, with the pieces its
/// Jacobians need.
struct PoseResidual {
    /// `Log(m⁻¹ x)` or `Log(m⁻¹ a⁻¹ b)`.
    xi: Vector3<f64>,
    /// `(sin, cos)` of `xi.z` as [`crate::geometry::sin_cos_unless_small`] gives them.
    sc: (f64, f64),
    /// Between only: `a⁻¹ b` as (x, y, cos, sin).
    rel: [f64; 4],
}

/// `m⁻¹ p` for a measurement `m` with `(cos, sin)` `mc` and a pose `(x, y, θ)`.
#[inline]
fn local_of(m: &Pose2, mc: [f64; 2], x: f64, y: f64, theta: f64) -> Pose2 {
    let (ux, uy) = (x - m.x, y - m.y);
    Pose2 {
        x: mc[0] * ux + mc[1] * uy,
        y: -mc[1] * ux + mc[0] * uy,
        theta: wrap_angle(theta - m.theta),
    }
}

/// Residual of a prior / between on poses (same maths as [`Factor::residual`], with the
/// variables' trigonometry taken from `cs`); `None` for other factors.
#[inline]
fn pose_residual(
    f: &Factor,
    mc: [f64; 2],
    state: &[Variable],
    cs: &[[f64; 2]],
    v: [u32; 2],
) -> Option<PoseResidual> {
    match (&f.measurement, &state[v[0] as usize]) {
        (Measurement::PriorPose2(m), Variable::Pose2(x)) => {
            let e = local_of(m, mc, x.x, x.y, x.theta);
            let sc = sin_cos_unless_small(e.theta);
            Some(PoseResidual {
                xi: e.log_sc(sc.0, sc.1),
                sc,
                rel: [0.0; 4],
            })
        }
        (Measurement::BetweenPose2(m), Variable::Pose2(a)) => {
            let Variable::Pose2(b) = &state[v[1] as usize] else {
                return None;
            };
            let [ca, sa] = cs[v[0] as usize];
            let [cb, sb] = cs[v[1] as usize];
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let tx = ca * dx + sa * dy;
            let ty = -sa * dx + ca * dy;
            let th = wrap_angle(b.theta - a.theta);
            let e = local_of(m, mc, tx, ty, th);
            let sc = sin_cos_unless_small(e.theta);
            Some(PoseResidual {
                xi: e.log_sc(sc.0, sc.1),
                sc,
                rel: [tx, ty, cb * ca + sb * sa, sb * ca - cb * sa],
            })
        }
        _ => None,
    }
}

/// Whitened linearisation of a prior / between on poses (same maths as
/// [`Factor::linearize_whitened`]); `None` for other factors.
#[inline]
fn pose_linearization(
    f: &Factor,
    mc: [f64; 2],
    state: &[Variable],
    cs: &[[f64; 2]],
    v: [u32; 2],
) -> Option<(Linearization, f64)> {
    let pr = pose_residual(f, mc, state, cs, v)?;
    let jinv = right_jacobian_inv_sc(&pr.xi, pr.sc.0, pr.sc.1);
    let mut l = Linearization {
        r: pr.xi,
        j: [jinv, Matrix3::zeros()],
    };
    if v[1] != NONE {
        // Ad((a⁻¹ b)⁻¹) = [[c, s, y'], [−s, c, −x'], [0, 0, 1]] with (x', y') = −Rᵀ t
        let [tx, ty, c, s] = pr.rel;
        let xi = -(c * tx + s * ty);
        let yi = -(-s * tx + c * ty);
        let ad = Matrix3::new(c, s, yi, -s, c, -xi, 0.0, 0.0, 1.0);
        l.j = [-(jinv * ad), jinv];
    }
    let r = f.noise.sqrt_information();
    l.r = r * l.r;
    l.j[0] = r * l.j[0];
    l.j[1] = r * l.j[1];
    let e2 = l.r.norm_squared();
    match f.robust {
        RobustKernel::None => Some((l, 0.5 * e2)),
        k => {
            let e = e2.sqrt();
            let w = k.weight(e).sqrt();
            l.r *= w;
            l.j[0] *= w;
            l.j[1] *= w;
            Some((l, k.loss(e)))
        }
    }
}

/// Block id of the off-diagonal block of variables `a ≠ b` (elimination indices), if present.
fn off_block(
    lower_ptr: &[u32],
    lower_idx: &[u32],
    diag_block: &[u32],
    a: usize,
    b: usize,
) -> Option<u32> {
    let (lo, hi) = (a.min(b), a.max(b));
    let seg = &lower_idx[lower_ptr[lo] as usize..lower_ptr[lo + 1] as usize];
    let pos = seg.binary_search(&(hi as u32)).ok()?;
    Some(diag_block[lo] + 1 + pos as u32)
}

/// CSC pattern of the transpose (sorted rows).
fn transpose_pattern(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> (Vec<usize>, Vec<usize>) {
    let mut count = vec![0usize; n + 1];
    for &r in row_idx {
        count[r + 1] += 1;
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let mut next = count.clone();
    let mut rows = vec![0usize; row_idx.len()];
    for j in 0..n {
        for &r in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            rows[next[r]] = j;
            next[r] += 1;
        }
    }
    (count, rows)
}

fn add_diag(h: &mut [f64], base: &BlockBase, m: &Matrix3<f64>, d: usize) {
    for q in 0..d {
        let b = base[q] as usize;
        for p in q..d {
            h[b + p - q] += m[(p, q)];
        }
    }
}

fn add_off(h: &mut [f64], base: &BlockBase, m: &Matrix3<f64>, rows: usize, cols: usize) {
    for q in 0..cols {
        let b = base[q] as usize;
        for p in 0..rows {
            h[b + p] += m[(p, q)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point2;
    use crate::graph::FactorGraph;
    use crate::noise::Gaussian;
    use nlslam_seed::{Purpose, Stream};
    use rand::RngExt;

    fn pose(r: &mut nlslam_seed::Rng, small: bool) -> Pose2 {
        let th = if small {
            r.random_range(-2e-5..2e-5)
        } else {
            r.random_range(-3.14159..3.14159)
        };
        Pose2::new(r.random_range(-5.0..5.0), r.random_range(-5.0..5.0), th)
    }

    /// The cached-trigonometry prior / between paths agree with `Factor::linearize_whitened`
    /// and `Factor::error`, including near-zero residual angles, angles near ±π and robust
    /// kernels.
    #[test]
    fn pose_fast_paths_match_the_factor_code() {
        let mut rng = Stream::new(11, "solver-system-fast-path", Purpose::Other("test"));
        let info =
            DMatrix::from_row_slice(3, 3, &[40.0, 3.0, 1.0, 3.0, 20.0, -2.0, 1.0, -2.0, 90.0]);
        let noise = Gaussian::from_information(&info).unwrap();
        let kernels = [
            RobustKernel::None,
            RobustKernel::Huber { k: 1.345 },
            RobustKernel::Cauchy { k: 0.1 },
            RobustKernel::GemanMcClure { k: 1.0 },
            RobustKernel::Tukey { k: 4.6851 },
            RobustKernel::Welsch { k: 2.9846 },
        ];
        for draw in 0..600 {
            let small = draw % 3 == 0;
            let a = pose(&mut rng, small);
            let b = if small {
                // b ≈ a ∘ m so that the residual angle is tiny
                a.compose(&pose(&mut rng, true))
            } else {
                pose(&mut rng, false)
            };
            let m = pose(&mut rng, small);
            let k = kernels[draw % kernels.len()];
            let fs = [
                Factor::prior_pose2(Key::pose(0), m, noise).with_robust(k),
                Factor::between_pose2(Key::pose(0), Key::pose(1), m, noise).with_robust(k),
            ];
            let state = [Variable::Pose2(a), Variable::Pose2(b)];
            let cs = heading_cs(&state);
            for (fi, f) in fs.iter().enumerate() {
                let v = if fi == 0 { [0, NONE] } else { [0, 1] };
                let (fast, e_fast) =
                    pose_linearization(f, measurement_cs(f), &state, &cs, v).unwrap();
                let (slow, e_slow) = f.linearize_whitened(&state[0], &state[1]);
                let scale = 1.0 + slow.r.norm() + slow.j[0].norm() + slow.j[1].norm();
                assert!((fast.r - slow.r).norm() <= 1e-10 * scale, "{draw} {fi} r");
                assert!(
                    (fast.j[0] - slow.j[0]).norm() <= 1e-10 * scale,
                    "{draw} {fi} ja"
                );
                assert!(
                    (fast.j[1] - slow.j[1]).norm() <= 1e-10 * scale,
                    "{draw} {fi} jb"
                );
                assert!(
                    (e_fast - e_slow).abs() <= 1e-10 * (1.0 + e_slow),
                    "{draw} {fi} e"
                );
                let pr = pose_residual(f, measurement_cs(f), &state, &cs, v).unwrap();
                let w = f.noise.sqrt_information() * pr.xi;
                let e_res = f.robust.loss(w.norm());
                let e_ref = f.error(&state[0], &state[1]);
                assert!(
                    (e_res - e_ref).abs() <= 1e-10 * (1.0 + e_ref),
                    "{draw} {fi} err"
                );
            }
        }
    }

    /// `new_checked` reports the same typed errors as `FactorGraph::check` then
    /// `check_anchored`, and its state matches `gather`.
    #[test]
    fn one_pass_checks_match_the_graph_checks() {
        let s3 = Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap();
        let s2 = Gaussian::from_sigmas(&[0.1, 0.1]).unwrap();
        let p = Pose2::new(1.0, 0.5, 0.3);
        let mut values = Values::new();
        for i in 0..4 {
            values.insert_pose(Key::pose(i), p).unwrap();
        }
        values
            .insert_point(Key::landmark(0), Point2::new(1.0, 2.0))
            .unwrap();
        values.insert_pose(Key::waypoint(9), p).unwrap(); // untouched by any factor
        let cases: Vec<Vec<Factor>> = vec![
            // fine
            vec![
                Factor::prior_pose2(Key::pose(0), p, s3),
                Factor::between_pose2(Key::pose(0), Key::pose(1), p, s3),
                Factor::pose_point(Key::pose(1), Key::landmark(0), Point2::new(1.0, 0.0), s2),
            ],
            // missing variable
            vec![
                Factor::prior_pose2(Key::pose(0), p, s3),
                Factor::between_pose2(Key::pose(0), Key::pose(7), p, s3),
            ],
            // wrong type (landmark used as a pose), after a fine factor
            vec![
                Factor::prior_pose2(Key::pose(0), p, s3),
                Factor::between_pose2(Key::pose(0), Key::landmark(0), p, s3),
            ],
            // two components, the second without a unary factor
            vec![
                Factor::prior_pose2(Key::pose(0), p, s3),
                Factor::between_pose2(Key::pose(2), Key::pose(3), p, s3),
                Factor::between_pose2(Key::pose(0), Key::pose(1), p, s3),
            ],
        ];
        for (ci, fs) in cases.iter().enumerate() {
            let mut g = FactorGraph::new();
            for f in fs {
                g.add(*f).unwrap();
            }
            let want = g.check(&values).and_then(|_| g.check_anchored());
            let got = LinearSystem::new_checked(g.factors(), &values);
            match (want, got) {
                (Ok(()), Ok((sys, state))) => {
                    assert_eq!(state, sys.gather(&values), "case {ci}");
                    let back = sys.values_from(&values, &state);
                    assert_eq!(back, values, "case {ci}");
                }
                (Err(w), Err(g)) => assert_eq!(w.to_string(), g.to_string(), "case {ci}"),
                (w, g) => panic!("case {ci}: {w:?} vs {:?}", g.map(|_| ())),
            }
        }
    }

    /// Our supernodal factorisation + solve agree with a dense Cholesky solve of the same `H`,
    /// on graphs from a chain (narrow supernodes) to nearly dense (wide supernodes, faer's dense
    /// kernels); a singular `H` is reported, not mis-solved.
    /// `leverage_of` (forward solves restricted to elimination-tree paths) equals `J Σ Jᵀ` with
    /// `Σ` the joint covariance of the factor's variables from full forward solves, for every
    /// factor of pose graphs with few and many closures, a landmark and unary factors.
    #[test]
    fn leverage_matches_the_joint_covariance() {
        let mut rng = Stream::new(5, "solver-system-leverage", Purpose::Other("test"));
        let s3 = Gaussian::from_sigmas(&[0.1, 0.2, 0.05]).unwrap();
        let s2 = Gaussian::from_sigmas(&[0.1, 0.3]).unwrap();
        for (poses, closures) in [(30usize, 3usize), (80, 120)] {
            let mut values = Values::new();
            let mut g = FactorGraph::new();
            for i in 0..poses {
                values
                    .insert_pose(Key::pose(i as u64), pose(&mut rng, false))
                    .unwrap();
            }
            values
                .insert_point(Key::landmark(0), Point2::new(1.0, 2.0))
                .unwrap();
            g.add(Factor::prior_pose2(Key::pose(0), pose(&mut rng, false), s3))
                .unwrap();
            for i in 1..poses {
                let (a, b) = (Key::pose(i as u64 - 1), Key::pose(i as u64));
                g.add(Factor::between_pose2(a, b, pose(&mut rng, false), s3))
                    .unwrap();
            }
            for _ in 0..closures {
                let a = rng.random_range(0..poses as u64);
                let b = rng.random_range(0..poses as u64);
                if a != b {
                    let m = pose(&mut rng, false);
                    g.add(Factor::between_pose2(Key::pose(a), Key::pose(b), m, s3))
                        .unwrap();
                }
            }
            for i in [3u64, 7, 20] {
                g.add(Factor::pose_point(
                    Key::pose(i),
                    Key::landmark(0),
                    Point2::new(0.5, -1.0),
                    s2,
                ))
                .unwrap();
            }
            let (mut sys, state) = LinearSystem::new_checked(g.factors(), &values).unwrap();
            sys.linearize(g.factors(), &state);
            sys.factorize(0.0, false, 0.0, 0.0).unwrap();
            for (fi, f) in g.factors().iter().enumerate() {
                let v = sys.fvars[fi];
                let (a, b) = (v[0] as usize, v[1]);
                let vb = if b == NONE { a } else { b as usize };
                let (lin, _) = f.linearize_whitened(&state[a], &state[vb]);
                let d = f.measurement.dim();
                let got = sys.leverage_of(sys.fvars[fi], &lin.j, d);
                let vars: Vec<usize> = if b == NONE {
                    vec![a]
                } else {
                    vec![a, b as usize]
                };
                let cov = sys.covariance(&vars).unwrap();
                let cols: usize = vars.iter().map(|&x| sys.dims[x]).sum();
                let mut j = DMatrix::<f64>::zeros(d, cols);
                let mut o = 0;
                for (slot, &x) in vars.iter().enumerate() {
                    for r in 0..d {
                        for c in 0..sys.dims[x] {
                            j[(r, o + c)] = lin.j[slot][(r, c)];
                        }
                    }
                    o += sys.dims[x];
                }
                let want = &j * cov * j.transpose();
                for r in 0..3 {
                    for c in 0..3 {
                        let w = if r < d && c < d { want[(r, c)] } else { 0.0 };
                        assert!(
                            (got[(r, c)] - w).abs() <= 1e-9 * (1.0 + w.abs()),
                            "{poses}/{closures} factor {fi} ({r}, {c}): {} vs {w}",
                            got[(r, c)]
                        );
                    }
                }
            }
            assert!(sys.sn.work.iter().all(|&x| x == 0.0));
        }
    }

    #[test]
    fn supernodal_solve_matches_dense() {
        let mut rng = Stream::new(3, "solver-system-supernodal", Purpose::Other("test"));
        let s3 = Gaussian::from_sigmas(&[0.1, 0.2, 0.05]).unwrap();
        for (poses, closures) in [(40usize, 5usize), (60, 400), (150, 60)] {
            let mut values = Values::new();
            let mut g = FactorGraph::new();
            for i in 0..poses {
                values
                    .insert_pose(Key::pose(i as u64), pose(&mut rng, false))
                    .unwrap();
            }
            g.add(Factor::prior_pose2(Key::pose(0), pose(&mut rng, false), s3))
                .unwrap();
            for i in 1..poses {
                let (a, b) = (Key::pose(i as u64 - 1), Key::pose(i as u64));
                g.add(Factor::between_pose2(a, b, pose(&mut rng, false), s3))
                    .unwrap();
            }
            for _ in 0..closures {
                let a = rng.random_range(0..poses as u64);
                let b = rng.random_range(0..poses as u64);
                if a != b {
                    let m = pose(&mut rng, false);
                    g.add(Factor::between_pose2(Key::pose(a), Key::pose(b), m, s3))
                        .unwrap();
                }
            }
            let (mut sys, state) = LinearSystem::new_checked(g.factors(), &values).unwrap();
            sys.linearize(g.factors(), &state);
            let n = sys.n;
            let mut dense = DMatrix::<f64>::zeros(n, n);
            for j in 0..n {
                for p in sys.col_ptr[j]..sys.col_ptr[j + 1] {
                    let i = sys.row_idx[p];
                    dense[(i, j)] = sys.h[p];
                    dense[(j, i)] = sys.h[p];
                }
            }
            for lambda in [0.0, 1e-3] {
                sys.factorize(lambda, false, 0.0, 0.0).unwrap();
                let d = sys.solve();
                let mut hd = dense.clone();
                for i in 0..n {
                    hd[(i, i)] += lambda;
                }
                let rhs = -nalgebra::DVector::from_column_slice(&sys.g);
                let want = hd.clone().cholesky().unwrap().solve(&rhs);
                let got = nalgebra::DVector::from_column_slice(&d);
                let res = (&hd * &got - &rhs).norm() / rhs.norm();
                assert!(res < 1e-9, "{poses}/{closures} λ {lambda}: residual {res}");
                assert!(
                    (got - &want).norm() <= 1e-6 * (1.0 + want.norm()),
                    "{poses}/{closures} λ {lambda}"
                );
            }
            let wide = sys.sn.begin.windows(2).map(|w| w[1] - w[0]).max().unwrap();
            if closures >= 400 {
                assert!(wide >= DENSE_PANEL_WIDTH, "dense case has width {wide}");
            }
        }
        // singular: a pose whose heading nothing constrains (points only fix x, y)
        let mut values = Values::new();
        values
            .insert_pose(Key::pose(0), Pose2::new(0.0, 0.0, 0.0))
            .unwrap();
        values
            .insert_point(Key::landmark(0), Point2::new(1.0, 0.0))
            .unwrap();
        let s2 = Gaussian::from_sigmas(&[0.1, 0.1]).unwrap();
        let mut g = FactorGraph::new();
        g.add(Factor::prior_point2(
            Key::landmark(0),
            Point2::new(1.0, 0.0),
            s2,
        ))
        .unwrap();
        g.add(Factor::pose_point(
            Key::pose(0),
            Key::landmark(0),
            Point2::new(1.0, 0.0),
            s2,
        ))
        .unwrap();
        let (mut sys, state) = LinearSystem::new_checked(g.factors(), &values).unwrap();
        sys.linearize(g.factors(), &state);
        assert!(matches!(
            sys.factorize(0.0, false, 0.0, 0.0),
            Err(SolverError::Singular { .. })
        ));
    }
}
