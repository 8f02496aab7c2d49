//! The supernodal Cholesky factorisation `H + λD = L Lᵀ` of the Hessian layout: faer's symbolic
//! analysis lays out a supernodal `L` once per structure (identity ordering: the variables are
//! already AMD-ordered); our own left-looking numeric factorisation and triangular solves
//! ([`Supernodes`]) fill and use that layout every iteration with preallocated buffers.

use crate::error::SolverError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::{Accum, MatMut, MatRef, Par, Side};
use nalgebra::Matrix3;

use super::NONE;
use super::la;

/// faer's symbolic supernodal Cholesky of the `n × n` matrix whose lower CSC pattern is
/// `(col_ptr, row_idx)`, in the identity ordering, with our amalgamation ([`SUPERNODE_RELAX`]).
pub(super) fn symbolic_cholesky(
    n: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
) -> Result<SymbolicCholesky<usize>, SolverError> {
    // With the identity ordering faer's symbolic analysis reads its input as the *upper*
    // triangle, so it gets the transpose of our lower pattern; the numeric factorisation takes
    // the lower.
    let (ucol, urow) = transpose_pattern(n, col_ptr, row_idx);
    let sym = SymbolicSparseColMatRef::new_checked(n, n, &ucol, None, &urow);
    factorize_symbolic_cholesky(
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
    .map_err(la)
}

/// faer's supernodal layout of `L` (identity ordering), with what our numeric factorisation
/// precomputes on it. Supernode `s` owns columns `begin[s]..begin[s + 1]` (width `w`); its rows
/// below the diagonal block are `rows[rptr[s]..rptr[s + 1]]` (sorted); its values are a dense
/// column-major `(w + len) × w` block at `vptr[s]` of the value array (the diagonal block on top).
///
/// faer's own `factorize_numeric_llt` on this layout spends most of its time in per-update
/// dispatch for the small blocks SE(2) graphs give (3–40 columns); this left-looking loop does
/// the same arithmetic with plain, auto-vectorised loops and index maps computed once.
pub(super) struct Supernodes {
    pub begin: Vec<usize>,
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
    pub work: Vec<f64>,
    path: Vec<u32>,
    mark: Vec<u32>,
    stamp: u32,
}

/// Levenberg-Marquardt damping `λ D` added to `H`'s diagonal while it is factorised (see
/// [`LinearSystem::factorize`]).
#[derive(Clone, Copy)]
pub(super) struct Damping {
    pub lambda: f64,
    pub diagonal: bool,
    pub min_diag: f64,
    pub max_diag: f64,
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
pub(super) const DENSE_PANEL_WIDTH: usize = 32;

impl Supernodes {
    pub fn new(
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
    pub fn factorize(
        &mut self,
        a: &[f64],
        damp: Option<Damping>,
        l: &mut [f64],
    ) -> Result<(), usize> {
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
    pub fn path_gram(&mut self, l: &[f64], seeds: [usize; 6], d: usize) -> Matrix3<f64> {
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
    pub fn solve_in_place(&mut self, l: &[f64], x: &mut [f64]) {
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
