//! The Hessian layout: which variables the factors touch (checked against the values), their
//! elimination order (AMD on the variable *block* pattern), the scalar lower-triangular CSC
//! pattern of `H` in that order, and where each factor's Hessian blocks live in its value array.
//! Built once per graph structure; each linearisation then writes values straight into it.

use crate::error::SolverError;
use crate::factor::Factor;
use crate::graph::UnionFind;
use crate::key::Key;
use crate::values::{Values, Variable};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;
use nalgebra::Matrix3;
use std::collections::BTreeMap;

use super::la;

/// "No variable" in the `u32` index arrays (the second variable of a unary factor, a value no
/// factor touches).
pub(crate) const NONE: u32 = u32::MAX;

/// Where one Hessian block lives: for each of its (up to 3) columns, the index in the CSC value
/// array of its first row.
pub(super) type BlockBase = [u32; 3];

/// The variables `factors` touch, numbered by first appearance.
pub(super) struct Touched {
    pub keys0: Vec<Key>,
    pub state0: Vec<Variable>,
    /// Per factor: variable ids (second NONE for unary).
    pub fv0: Vec<[u32; 2]>,
    /// Per value (key order): variable id or NONE.
    pub value_var0: Vec<u32>,
}

/// One pass over `factors`: every key must be in `values` ([`SolverError::MissingVariable`]);
/// with `check_types`, of the factor's variable type ([`SolverError::WrongVariableType`]), in
/// the order [`FactorGraph::check`](crate::FactorGraph::check) reports them. Keys are found by
/// binary search in the key-ordered value list (no map lookups).
pub(super) fn touched(
    factors: &[Factor],
    values: &Values,
    check_types: bool,
) -> Result<Touched, SolverError> {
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
pub(super) fn check_anchored(t: &Touched) -> Result<(), SolverError> {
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

/// The layout of `H` for one graph structure, variables in elimination order.
pub(crate) struct Layout {
    /// Keys in elimination order.
    pub keys: Vec<Key>,
    /// Tangent dimension of each variable (3 for SE(2), 2 for R²).
    pub dims: Vec<usize>,
    /// First scalar column of each variable; `offsets[nv] = n`.
    pub offsets: Vec<usize>,
    /// Elimination index of each key.
    pub index: BTreeMap<Key, usize>,
    /// Scalar dimension.
    pub n: usize,
    /// Per factor: variable indices (second = NONE for unary).
    pub fvars: Vec<[u32; 2]>,
    /// Per factor: block ids of (diag a, diag b, off-diagonal).
    pub fslots: Vec<[u32; 3]>,
    /// Per block id: where the block's columns start in the value array.
    pub blocks: Vec<BlockBase>,
    /// Per value of the `Values` the layout was built from (key order): the variable's index in
    /// elimination order, or NONE when no factor touches it.
    pub value_var: Vec<u32>,
    /// Lower CSC pattern of `H` (the diagonal first in each column).
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Variable of each scalar column.
    pub scalar_var: Vec<u32>,
}

/// AMD ordering of the symmetric pattern `(col, row)` (CSC, `n` columns): the elimination
/// order `fwd` (elimination index → column) and its inverse `inv`. Both empty when `n = 0`.
/// The one AMD call of the crate: the batch layout and iSAM2's re-elimination use it.
pub(crate) fn amd_order(
    n: usize,
    col: &[usize],
    row: &[usize],
) -> Result<(Vec<usize>, Vec<usize>), SolverError> {
    let mut fwd = vec![0usize; n];
    let mut inv = vec![0usize; n];
    if n > 0 {
        let sym = SymbolicSparseColMatRef::new_checked(n, n, col, None, row);
        let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(n, row.len())).map_err(la)?;
        amd::order(
            &mut fwd,
            &mut inv,
            sym,
            amd::Control::default(),
            MemStack::new(&mut mem),
        )
        .map_err(la)?;
    }
    Ok((fwd, inv))
}

impl Layout {
    /// Orders the variables of `t` by AMD on their block pattern and lays out `H`; returns the
    /// layout and the elimination index of each variable (by first-appearance id).
    pub(super) fn new(t: &Touched) -> Result<(Layout, Vec<usize>), SolverError> {
        let nv = t.keys0.len();
        let (bcol, brow) = block_adjacency(nv, &t.fv0);
        let (fwd, inv) = amd_order(nv, &bcol, &brow)?;
        let layout = Self::with_order(t, &bcol, &brow, &fwd, &inv)?;
        Ok((layout, inv))
    }

    /// The layout for the elimination order `fwd` (elimination index → first-appearance id)
    /// with inverse `inv`, over the block adjacency `(bcol, brow)`.
    #[allow(clippy::needless_range_loop)]
    fn with_order(
        t: &Touched,
        bcol: &[usize],
        brow: &[usize],
        fwd: &[usize],
        inv: &[usize],
    ) -> Result<Layout, SolverError> {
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
        let mut fvars = Vec::with_capacity(t.fv0.len());
        let mut fslots = Vec::with_capacity(t.fv0.len());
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
        Ok(Layout {
            keys,
            dims,
            offsets,
            index,
            n,
            fvars,
            fslots,
            blocks,
            value_var,
            col_ptr,
            row_idx,
            scalar_var,
        })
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

pub(super) fn add_diag(h: &mut [f64], base: &BlockBase, m: &Matrix3<f64>, d: usize) {
    for q in 0..d {
        let b = base[q] as usize;
        for p in q..d {
            h[b + p - q] += m[(p, q)];
        }
    }
}

pub(super) fn add_off(h: &mut [f64], base: &BlockBase, m: &Matrix3<f64>, rows: usize, cols: usize) {
    for q in 0..cols {
        let b = base[q] as usize;
        for p in 0..rows {
            h[b + p] += m[(p, q)];
        }
    }
}
