//! The sparse normal equations `H δ = −g` of a linearised factor graph, on faer.
//!
//! Three concepts, one module each:
//! * [`layout`]: built once per graph structure — the variables the factors touch, ordered by
//!   AMD on the *block* pattern (one node per variable), the scalar lower-triangular CSC pattern
//!   of `H` in that order, and where every factor's Hessian blocks live in the value array;
//! * [`pose_fast_path`]: SE(2) priors and betweens linearised with cached trigonometry, the
//!   bulk of a pose graph's linearisation;
//! * [`supernodal`]: faer's symbolic analysis lays out a supernodal `L` once; our own
//!   left-looking supernodal numeric factorisation and triangular solves fill and use that
//!   layout every iteration with preallocated buffers.
//!
//! [`LinearSystem`] ties them together for the optimisers, GNC and the marginals (which read
//! the same factor through faer's supernodal forward solve).

mod layout;
mod pose_fast_path;
mod supernodal;

pub(crate) use layout::{NONE, amd_order};

use crate::error::SolverError;
use crate::factor::Factor;
use crate::key::Key;
use crate::values::{Values, Variable};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    SymbolicCholesky, SymbolicCholeskyRaw, supernodal::SupernodalLltRef,
};
use faer::{Conj, MatMut, Par};
use layout::{Layout, Touched, add_diag, add_off, check_anchored, touched};
use nalgebra::{DMatrix, Matrix3};
use pose_fast_path::{heading_cs, measurement_cs, pose_linearization, pose_residual};
use supernodal::{Damping, Supernodes, symbolic_cholesky};

/// A factor graph's normal equations in a fixed layout, with the last numeric factorisation.
pub(crate) struct LinearSystem {
    /// Variables, ordering, the CSC pattern of `H` and the factors' block addresses.
    pub layout: Layout,
    /// Per factor: `(cos, sin)` of the measured heading (SE(2) measurements; `(1, 0)` otherwise).
    fcs: Vec<[f64; 2]>,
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
        let (layout, inv) = Layout::new(t)?;
        let n = layout.n;
        let symbolic = symbolic_cholesky(n, &layout.col_ptr, &layout.row_idx)?;
        let lv = symbolic.len_val();
        let sn = Supernodes::new(&symbolic, n, &layout.col_ptr, &layout.row_idx)?;
        let nnz = layout.row_idx.len();
        Ok((
            LinearSystem {
                layout,
                fcs: factors.iter().map(measurement_cs).collect(),
                symbolic,
                sn,
                h: vec![0.0; nnz],
                g: vec![0.0; n],
                l_vals: vec![0.0; lv],
            },
            inv,
        ))
    }

    /// `values` (the very `Values` the system was built from) with the variables the factors
    /// touch replaced by `state`: one ordered pass, no per-key map updates.
    pub fn values_from(&self, values: &Values, state: &[Variable]) -> Values {
        debug_assert_eq!(values.len(), self.layout.value_var.len());
        Values::from_sorted_pairs(
            values
                .iter()
                .zip(&self.layout.value_var)
                .map(|((k, v), &e)| (k, if e == NONE { *v } else { state[e as usize] })),
        )
    }

    fn vars<'a>(&self, state: &'a [Variable], fi: usize) -> (&'a Variable, &'a Variable) {
        let v = self.layout.fvars[fi];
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
            let v = self.layout.fvars[fi];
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
                let v = self.layout.fvars[fi];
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
            let v = self.layout.fvars[fi];
            let a = v[0] as usize;
            let (lin, e) = match pose_linearization(f, self.fcs[fi], state, &cs, v) {
                Some(x) => x,
                None => {
                    let (va, vb) = self.vars(state, fi);
                    f.linearize_whitened(va, vb)
                }
            };
            err += e;
            let slots = self.layout.fslots[fi];
            let ja = &lin.j[0];
            let da = self.layout.dims[a];
            add_diag(
                &mut self.h,
                &self.layout.blocks[slots[0] as usize],
                &ja.tr_mul(ja),
                da,
            );
            let ga = ja.tr_mul(&lin.r);
            let oa = self.layout.offsets[a];
            for p in 0..da {
                self.g[oa + p] += ga[p];
            }
            if v[1] != NONE {
                let b = v[1] as usize;
                let jb = &lin.j[1];
                let db = self.layout.dims[b];
                add_diag(
                    &mut self.h,
                    &self.layout.blocks[slots[1] as usize],
                    &jb.tr_mul(jb),
                    db,
                );
                let gb = jb.tr_mul(&lin.r);
                let ob = self.layout.offsets[b];
                for p in 0..db {
                    self.g[ob + p] += gb[p];
                }
                let base = &self.layout.blocks[slots[2] as usize];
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
            Some(p) => p.arrays().0[index.min(self.layout.n - 1)],
            None => index,
        };
        self.layout.keys[self.layout.scalar_var[i.min(self.layout.n - 1)] as usize]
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
        if self.layout.n == 0 {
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
        if self.layout.n == 0 {
            return x;
        }
        self.sn.solve_in_place(&self.l_vals, &mut x);
        x
    }

    /// `δᵀ H δ` with the undamped `H`.
    pub fn quad(&self, d: &[f64]) -> f64 {
        let mut s = 0.0;
        for j in 0..self.layout.n {
            let dj = d[j];
            let (lo, hi) = (self.layout.col_ptr[j], self.layout.col_ptr[j + 1]);
            // first entry is the diagonal
            s += self.h[lo] * dj * dj;
            let mut acc = 0.0;
            for p in lo + 1..hi {
                acc += self.h[p] * d[self.layout.row_idx[p]];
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
            .map(|(i, v)| {
                v.retract(&d[self.layout.offsets[i]..self.layout.offsets[i] + self.layout.dims[i]])
            })
            .collect()
    }

    /// Joint covariance of `vars` (elimination indices) from the last factorisation, which must
    /// be of the undamped `H`: `Σ = Yᵀ Y` with `Y = L⁻¹ P E` (one forward solve per column).
    pub fn covariance(&self, vars: &[usize]) -> Result<DMatrix<f64>, SolverError> {
        let cols: Vec<usize> = vars
            .iter()
            .flat_map(|&v| self.layout.offsets[v]..self.layout.offsets[v] + self.layout.dims[v])
            .collect();
        let k = cols.len();
        let n = self.layout.n;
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
    /// `J H⁻¹ Jᵀ` for a factor on variables `vars` (elimination indices; the second `NONE`
    /// for a unary factor; the factor need not be one of the system's) with whitened Jacobian
    /// blocks `j` and residual dimension `d`, from the last factorisation, which must be of the
    /// undamped `H`: the block of the hat matrix that leave-one-out and addition tests of that
    /// factor need. One forward solve per residual row, restricted to the elimination-tree
    /// paths from the factor's variables to the root (see `Supernodes::path_gram`): far cheaper
    /// than a full solve on large graphs.
    pub fn leverage_of(&mut self, vars: [u32; 2], j: &[Matrix3<f64>; 2], d: usize) -> Matrix3<f64> {
        let n = self.layout.n;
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
            let (o, dv) = (self.layout.offsets[v], self.layout.dims[v]);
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

#[cfg(test)]
mod tests {
    use super::supernodal::DENSE_PANEL_WIDTH;
    use super::*;
    use crate::geometry::{Point2, Pose2};
    use crate::graph::FactorGraph;
    use crate::noise::Gaussian;
    use nlslam_seed::{Purpose, Stream};
    use rand::RngExt;

    #[expect(
        clippy::approx_constant,
        reason = "angles drawn just inside (−π, π); the test draws depend on these bounds"
    )]
    /// A random pose in ±5 m; heading within ±2e-5 rad (`small`) or just inside (−π, π).
    pub(super) fn pose(r: &mut nlslam_seed::Rng, small: bool) -> Pose2 {
        let th = if small {
            r.random_range(-2e-5..2e-5)
        } else {
            r.random_range(-3.14159..3.14159)
        };
        Pose2::new(r.random_range(-5.0..5.0), r.random_range(-5.0..5.0), th)
    }

    /// A chain of `poses` random poses with a prior on the first, odometry between neighbours
    /// and up to `closures` random loop closures (self-pairs skipped), all with noise `s3`;
    /// the values hold the random initial poses. Draws in that order from `rng`.
    fn random_pose_graph(
        rng: &mut nlslam_seed::Rng,
        poses: usize,
        closures: usize,
        s3: Gaussian,
    ) -> (Values, FactorGraph) {
        let mut values = Values::new();
        let mut g = FactorGraph::new();
        for i in 0..poses {
            values
                .insert_pose(Key::pose(i as u64), pose(rng, false))
                .unwrap();
        }
        g.add(Factor::prior_pose2(Key::pose(0), pose(rng, false), s3))
            .unwrap();
        for i in 1..poses {
            let (a, b) = (Key::pose(i as u64 - 1), Key::pose(i as u64));
            g.add(Factor::between_pose2(a, b, pose(rng, false), s3))
                .unwrap();
        }
        for _ in 0..closures {
            let a = rng.random_range(0..poses as u64);
            let b = rng.random_range(0..poses as u64);
            if a != b {
                let m = pose(rng, false);
                g.add(Factor::between_pose2(Key::pose(a), Key::pose(b), m, s3))
                    .unwrap();
            }
        }
        (values, g)
    }

    /// `new_checked` reports the same typed errors as `FactorGraph::check` then
    /// `check_anchored`, and its state is the values' variables in elimination order.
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
                    let gathered: Vec<Variable> = sys
                        .layout
                        .keys
                        .iter()
                        .map(|k| *values.get(*k).unwrap())
                        .collect();
                    assert_eq!(state, gathered, "case {ci}");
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
            let (mut values, mut g) = random_pose_graph(&mut rng, poses, closures, s3);
            values
                .insert_point(Key::landmark(0), Point2::new(1.0, 2.0))
                .unwrap();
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
                let v = sys.layout.fvars[fi];
                let (a, b) = (v[0] as usize, v[1]);
                let vb = if b == NONE { a } else { b as usize };
                let (lin, _) = f.linearize_whitened(&state[a], &state[vb]);
                let d = f.measurement.dim();
                let got = sys.leverage_of(sys.layout.fvars[fi], &lin.j, d);
                let vars: Vec<usize> = if b == NONE {
                    vec![a]
                } else {
                    vec![a, b as usize]
                };
                let cov = sys.covariance(&vars).unwrap();
                let cols: usize = vars.iter().map(|&x| sys.layout.dims[x]).sum();
                let mut j = DMatrix::<f64>::zeros(d, cols);
                let mut o = 0;
                for (slot, &x) in vars.iter().enumerate() {
                    for r in 0..d {
                        for c in 0..sys.layout.dims[x] {
                            j[(r, o + c)] = lin.j[slot][(r, c)];
                        }
                    }
                    o += sys.layout.dims[x];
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
            let (values, g) = random_pose_graph(&mut rng, poses, closures, s3);
            let (mut sys, state) = LinearSystem::new_checked(g.factors(), &values).unwrap();
            sys.linearize(g.factors(), &state);
            let n = sys.layout.n;
            let mut dense = DMatrix::<f64>::zeros(n, n);
            for j in 0..n {
                for p in sys.layout.col_ptr[j]..sys.layout.col_ptr[j + 1] {
                    let i = sys.layout.row_idx[p];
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
