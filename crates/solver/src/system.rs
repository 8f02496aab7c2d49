//! The sparse normal equations `H δ = −g` of a linearised factor graph, on faer.
//!
//! Built once per graph structure: variables are ordered by AMD on the *block* pattern
//! (one node per variable), the scalar lower-triangular CSC pattern of `H` is laid out in that
//! order, and every factor learns where its Hessian blocks live in the value array. Each
//! linearisation then writes values straight into that fixed pattern, and faer's supernodal
//! Cholesky reuses one symbolic analysis and preallocated buffers (`Par::Seq`).

use crate::error::SolverError;
use crate::factor::Factor;
use crate::key::Key;
use crate::values::{Values, Variable};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky, supernodal::SupernodalLltRef,
};
use faer::sparse::linalg::{SupernodalThreshold, amd};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use nalgebra::{DMatrix, Matrix3};
use std::collections::{BTreeMap, HashMap};

const NONE: u32 = u32::MAX;

/// Where one Hessian block lives: for each of its (up to 3) columns, the index in the CSC value
/// array of its first row.
type BlockBase = [u32; 3];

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
    blocks: Vec<BlockBase>,
    /// Per variable: later neighbours (elimination order) and their off-diagonal block ids.
    lower: Vec<Vec<u32>>,
    off_blocks: Vec<Vec<u32>>,
    diag_block: Vec<u32>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    diag_pos: Vec<usize>,
    scalar_var: Vec<u32>,
    symbolic: SymbolicCholesky<usize>,
    /// Hessian values (lower CSC), gradient `g = Jᵀ r`, damped copy, L values.
    pub h: Vec<f64>,
    pub g: Vec<f64>,
    hd: Vec<f64>,
    l_vals: Vec<f64>,
    mem: MemBuffer,
}

fn la(e: impl std::fmt::Debug) -> SolverError {
    SolverError::LinearAlgebra(format!("{e:?}"))
}

impl LinearSystem {
    /// Builds the structure for `factors` over `values` (checked by the caller). Variables are
    /// those the factors touch. `constrained_last`: keys forced to the end of the ordering.
    pub fn new(factors: &[Factor], values: &Values) -> Result<LinearSystem, SolverError> {
        // 1. variables in first-appearance order
        // lookups only (never iterated), so a HashMap does not leak any order
        let mut index0: HashMap<Key, usize> = HashMap::with_capacity(values.len());
        let mut keys0: Vec<Key> = Vec::new();
        let mut fv0: Vec<[u32; 2]> = Vec::with_capacity(factors.len());
        for (fi, f) in factors.iter().enumerate() {
            let mut v = [NONE; 2];
            for (s, k) in f.keys().iter().enumerate() {
                if !values.contains(*k) {
                    return Err(SolverError::MissingVariable {
                        factor: fi,
                        key: *k,
                    });
                }
                let n = keys0.len();
                let id = *index0.entry(*k).or_insert_with(|| {
                    keys0.push(*k);
                    n
                });
                v[s] = id as u32;
            }
            fv0.push(v);
        }
        let nv = keys0.len();
        // 2. block adjacency (full symmetric pattern incl. diagonal), sorted
        let mut adj: Vec<Vec<u32>> = (0..nv).map(|i| vec![i as u32]).collect();
        for v in &fv0 {
            if v[1] != NONE {
                adj[v[0] as usize].push(v[1]);
                adj[v[1] as usize].push(v[0]);
            }
        }
        for a in adj.iter_mut() {
            a.sort_unstable();
            a.dedup();
        }
        // 3. AMD on the block pattern
        let mut bcol = Vec::with_capacity(nv + 1);
        let mut brow = Vec::new();
        bcol.push(0usize);
        for a in &adj {
            brow.extend(a.iter().map(|&x| x as usize));
            bcol.push(brow.len());
        }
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
        Self::with_order(factors, values, &keys0, &fv0, &adj, &fwd, &inv)
    }

    #[allow(clippy::too_many_arguments)]
    fn with_order(
        factors: &[Factor],
        values: &Values,
        keys0: &[Key],
        fv0: &[[u32; 2]],
        adj: &[Vec<u32>],
        fwd: &[usize],
        inv: &[usize],
    ) -> Result<LinearSystem, SolverError> {
        let nv = keys0.len();
        let keys: Vec<Key> = fwd.iter().map(|&o| keys0[o]).collect();
        let dims: Vec<usize> = keys
            .iter()
            .map(|k| values.get(*k).map(|v| v.dim()).unwrap_or(0))
            .collect();
        let mut offsets = Vec::with_capacity(nv + 1);
        let mut n = 0usize;
        for d in &dims {
            offsets.push(n);
            n += d;
        }
        offsets.push(n);
        // neighbours after each variable, in elimination order
        let mut lower: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for (old, a) in adj.iter().enumerate() {
            let p = inv[old];
            for &u in a {
                let pu = inv[u as usize];
                if pu > p {
                    lower[p].push(pu as u32);
                }
            }
        }
        for l in lower.iter_mut() {
            l.sort_unstable();
        }
        // scalar CSC (lower) and block bases
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut diag_pos = Vec::with_capacity(n);
        let mut scalar_var = Vec::with_capacity(n);
        let mut diag_block = vec![0u32; nv];
        let mut off_blocks: Vec<Vec<u32>> = vec![Vec::new(); nv];
        let mut blocks: Vec<BlockBase> = Vec::new();
        col_ptr.push(0usize);
        for v in 0..nv {
            let dv = dims[v];
            let ov = offsets[v];
            let mut dbase = [0u32; 3];
            let mut obases: Vec<BlockBase> = vec![[0u32; 3]; lower[v].len()];
            for q in 0..dv {
                let c = ov + q;
                scalar_var.push(v as u32);
                let start = row_idx.len();
                diag_pos.push(start);
                dbase[q] = start as u32;
                row_idx.extend(c..ov + dv);
                for (bi, &u) in lower[v].iter().enumerate() {
                    let u = u as usize;
                    obases[bi][q] = row_idx.len() as u32;
                    row_idx.extend(offsets[u]..offsets[u] + dims[u]);
                }
                col_ptr.push(row_idx.len());
            }
            diag_block[v] = blocks.len() as u32;
            blocks.push(dbase);
            for b in obases {
                off_blocks[v].push(blocks.len() as u32);
                blocks.push(b);
            }
        }
        if row_idx.len() > u32::MAX as usize {
            return Err(SolverError::LinearAlgebra("too many non-zeros".into()));
        }
        // factor slots
        let mut fvars = Vec::with_capacity(factors.len());
        let mut fslots = Vec::with_capacity(factors.len());
        for v in fv0 {
            let a = inv[v[0] as usize];
            if v[1] == NONE {
                fvars.push([a as u32, NONE]);
                fslots.push([diag_block[a], NONE, NONE]);
            } else {
                let b = inv[v[1] as usize];
                let (lo, hi) = (a.min(b), a.max(b));
                let pos = lower[lo]
                    .binary_search(&(hi as u32))
                    .map_err(|_| SolverError::LinearAlgebra("pattern".into()))?;
                fvars.push([a as u32, b as u32]);
                fslots.push([diag_block[a], diag_block[b], off_blocks[lo][pos]]);
            }
        }
        let index: BTreeMap<Key, usize> = keys.iter().enumerate().map(|(i, k)| (*k, i)).collect();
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
                ..Default::default()
            },
        )
        .map_err(la)?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let mem = MemBuffer::try_new(req).map_err(la)?;
        let nnz = row_idx.len();
        let lv = symbolic.len_val();
        Ok(LinearSystem {
            keys,
            dims,
            offsets,
            index,
            n,
            fvars,
            fslots,
            blocks,
            lower,
            off_blocks,
            diag_block,
            col_ptr,
            row_idx,
            diag_pos,
            scalar_var,
            symbolic,
            h: vec![0.0; nnz],
            g: vec![0.0; n],
            hd: vec![0.0; nnz],
            l_vals: vec![0.0; lv],
            mem,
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
            let (lo, hi) = (a.min(b), a.max(b));
            let Ok(pos) = self.lower[lo].binary_search(&(hi as u32)) else {
                return false;
            };
            fv.push([a as u32, b as u32]);
            fs.push([
                self.diag_block[a],
                self.diag_block[b],
                self.off_blocks[lo][pos],
            ]);
        }
        self.fvars.extend(fv);
        self.fslots.extend(fs);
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
        let mut e = 0.0;
        for (fi, f) in factors.iter().enumerate() {
            let (a, b) = self.vars(state, fi);
            e += f.error(a, b);
        }
        e
    }

    /// Linearises every factor at `state`, filling `h` (lower CSC) and `g = Jᵀ r`. Returns the
    /// error at `state`.
    pub fn linearize(&mut self, factors: &[Factor], state: &[Variable]) -> f64 {
        self.h.iter_mut().for_each(|x| *x = 0.0);
        self.g.iter_mut().for_each(|x| *x = 0.0);
        let mut err = 0.0;
        for (fi, f) in factors.iter().enumerate() {
            let v = self.fvars[fi];
            let a = v[0] as usize;
            let (va, vb) = self.vars(state, fi);
            let (lin, e) = f.linearize_whitened(va, vb);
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
        self.hd.copy_from_slice(&self.h);
        if lambda > 0.0 {
            for &p in &self.diag_pos {
                let d = if diagonal {
                    self.h[p].clamp(min_diag, max_diag)
                } else {
                    1.0
                };
                self.hd[p] += lambda * d;
            }
        }
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                self.n,
                self.n,
                &self.col_ptr,
                None,
                &self.row_idx,
            ),
            &self.hd,
        );
        let res = self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.l_vals,
            a,
            Side::Lower,
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut self.mem),
            Default::default(),
        );
        match res {
            Ok(_) => {
                if self.l_vals.iter().any(|x| !x.is_finite()) {
                    return Err(SolverError::Singular { key: self.keys[0] });
                }
                Ok(())
            }
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                Err(SolverError::Singular {
                    key: self.pivot_key(index),
                })
            }
        }
    }

    /// Solves `(H + λD) δ = −g` with the last factorisation; returns δ.
    pub fn solve(&mut self) -> Vec<f64> {
        let mut x: Vec<f64> = self.g.iter().map(|v| -v).collect();
        if self.n == 0 {
            return x;
        }
        let llt = LltRef::new(&self.symbolic, &self.l_vals);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut x, self.n, 1),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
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
