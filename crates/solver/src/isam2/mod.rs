//! A Bayes tree for incremental smoothing (iSAM2, Kaess et al. 2012), used by
//! [`crate::IncrementalSolver`].
//!
//! The linearised system `H δ = −g` (each factor linearised at its variables' linearisation
//! point θ) is held as a tree of cliques. A clique owns frontal variables `F` and a separator
//! `S` (variables eliminated later, all in its ancestors), and stores
//! * the conditional `p(δ_F | δ_S)` as the eliminated columns of the front: the lower Cholesky
//!   factor `L` of `H_FF`, `B = H_SF L⁻ᵀ` and `y = L⁻¹ g_F`, so `Lᵀ δ_F = −y − Bᵀ δ_S`;
//! * its cached marginal factor on `S` (the Schur complement `H_SS − B Bᵀ`, `g_S − B y`) that it
//!   passes to its parent.
//!
//! An update removes the cliques on the paths from the touched variables to the root, keeps the
//! subtrees below them (orphans) with their cached factors, re-orders the removed variables
//! (AMD, with the variables of new factors constrained last) and re-eliminates them together
//! with the orphans' cached factors, so its cost follows the size of the removed top, not of the
//! graph. Back-substitution runs from the roots and stops in subtrees whose separator did not
//! move by more than the wildfire threshold. Fluid relinearisation moves θ by δ for variables
//! with a large δ; every factor touching such a variable is relinearised and its first-eliminated
//! variable is marked, so no orphan ever holds a stale linearisation.
//!
//! Fronts are dense and column-major; the dense kernels are faer's (`Par::Seq`).

use crate::error::SolverError;
use crate::factor::Factor;
use crate::key::Key;
use crate::values::Variable;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{BlockStructure, matmul as tri_matmul};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

mod marginals;

const NONE: u32 = u32::MAX;

/// Fronts with at most this many frontal scalars are back-substituted by a hand-written loop
/// (faer's dispatch costs more than the arithmetic there).
const SMALL_FRONT: usize = 24;

/// A factor's whitened Hessian blocks and gradient at the linearisation point.
#[derive(Clone, Copy)]
struct Lin {
    /// `Jaᵀ Ja`, `Jbᵀ Jb`, `Jaᵀ Jb` (3×3, padded).
    h: [Matrix3<f64>; 3],
    /// `Jaᵀ r`, `Jbᵀ r`.
    g: [Vector3<f64>; 2],
}

struct Clique {
    frontals: Vec<u32>,
    sep: Vec<u32>,
    parent: u32,
    children: Vec<u32>,
    /// Scalar sizes of `F` and `S`.
    nf: usize,
    ns: usize,
    /// The eliminated columns of the front, `(nf + ns) × nf` column-major: `L` (lower) on top of
    /// `B`.
    cond: Vec<f64>,
    /// `y = L⁻¹ g_F`.
    y: Vec<f64>,
    /// Cached marginal factor on `S`: `ns × ns` column-major, lower triangle valid, and its
    /// gradient.
    cache_h: Vec<f64>,
    cache_g: Vec<f64>,
    /// Update number at which the clique was built (fresh cliques are always back-substituted).
    built: u64,
    alive: bool,
}

/// What one re-elimination did.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Stats {
    /// Variables re-eliminated.
    pub removed_vars: usize,
    /// Cliques whose conditional was re-solved in back-substitution.
    pub solved_cliques: usize,
    /// Orphan subtrees re-attached.
    pub orphans: usize,
}

/// The Bayes tree with its variables and linearised factors.
pub(crate) struct BayesTree {
    pub keys: Vec<Key>,
    dims: Vec<u8>,
    pub index: HashMap<Key, u32>,
    /// Linearisation points.
    pub theta: Vec<Variable>,
    /// Current solution of the linear system (tangent at θ).
    pub delta: Vec<[f64; 3]>,
    var_factors: Vec<Vec<u32>>,
    var_clique: Vec<u32>,
    /// Elimination rank (later = nearer the root), for re-eliminating without re-ordering.
    rank: Vec<u64>,
    next_rank: u64,
    factors: Vec<Factor>,
    fvars: Vec<[u32; 2]>,
    lin: Vec<Lin>,
    cliques: Vec<Clique>,
    free: Vec<u32>,
    roots: Vec<u32>,
    // scratch, one entry per variable
    mark: Vec<u64>,
    cmark: Vec<u64>,
    changed: Vec<u64>,
    pos: Vec<u32>,
    slot: Vec<u32>,
    /// Reused front buffer.
    front_buf: Vec<f64>,
    stamp: u64,
    updates: u64,
}

/// The column structure of a re-elimination (positions in its elimination order).
struct Columns {
    /// Orphans attached at each column (the first of their separator's columns).
    orph_at: Vec<Vec<u32>>,
    /// Each column's rows below the diagonal, sorted.
    structs: Vec<Vec<u32>>,
    /// Each column's children in the elimination tree.
    vchildren: Vec<Vec<u32>>,
}

/// Fundamental supernodes of a re-elimination: consecutive columns merged into one clique.
struct Supernodes {
    /// Supernode of each column.
    group_of: Vec<u32>,
    /// Each supernode's columns, ascending.
    groups: Vec<Vec<u32>>,
}

impl Supernodes {
    /// Merges column `j` into a child's group when the child's structure is `{j} ∪ struct(j)`.
    fn merge(cols: &Columns) -> Supernodes {
        let structs = &cols.structs;
        let vchildren = &cols.vchildren;
        let n = structs.len();
        let mut group_of: Vec<u32> = vec![NONE; n];
        let mut groups: Vec<Vec<u32>> = Vec::new();
        for j in 0..n {
            let mut merged = false;
            for &c in &vchildren[j] {
                if structs[c as usize].len() == structs[j].len() + 1 {
                    let g = group_of[c as usize];
                    if groups[g as usize].last() == Some(&c) {
                        groups[g as usize].push(j as u32);
                        group_of[j] = g;
                        merged = true;
                        break;
                    }
                }
            }
            if !merged {
                group_of[j] = groups.len() as u32;
                groups.push(vec![j as u32]);
            }
        }
        Supernodes { group_of, groups }
    }
}

fn singular(k: Key) -> SolverError {
    SolverError::Singular { key: k }
}

impl BayesTree {
    pub fn new() -> BayesTree {
        BayesTree {
            keys: Vec::new(),
            dims: Vec::new(),
            index: HashMap::new(),
            theta: Vec::new(),
            delta: Vec::new(),
            var_factors: Vec::new(),
            var_clique: Vec::new(),
            rank: Vec::new(),
            next_rank: 0,
            factors: Vec::new(),
            fvars: Vec::new(),
            lin: Vec::new(),
            cliques: Vec::new(),
            free: Vec::new(),
            roots: Vec::new(),
            mark: Vec::new(),
            cmark: Vec::new(),
            changed: Vec::new(),
            pos: Vec::new(),
            slot: Vec::new(),
            front_buf: Vec::new(),
            stamp: 0,
            updates: 0,
        }
    }

    pub fn num_vars(&self) -> usize {
        self.keys.len()
    }

    /// Adds a variable (not yet eliminated) at linearisation point `v`; returns its id.
    pub fn add_variable(&mut self, k: Key, v: Variable) -> u32 {
        let id = self.keys.len() as u32;
        self.keys.push(k);
        self.dims.push(v.dim() as u8);
        self.index.insert(k, id);
        self.theta.push(v);
        self.delta.push([0.0; 3]);
        self.var_factors.push(Vec::new());
        self.var_clique.push(NONE);
        self.rank.push(0);
        self.mark.push(0);
        self.cmark.push(0);
        self.changed.push(0);
        self.pos.push(NONE);
        self.slot.push(NONE);
        id
    }

    /// Adds a factor on existing variables (linearised at θ); returns the variable ids.
    pub fn add_factor(&mut self, f: Factor) -> [u32; 2] {
        let k = f.keys();
        let a = self.index[&k[0]];
        let b = if k.len() == 2 {
            self.index[&k[1]]
        } else {
            NONE
        };
        let id = self.factors.len() as u32;
        self.factors.push(f);
        self.fvars.push([a, b]);
        self.var_factors[a as usize].push(id);
        if b != NONE {
            self.var_factors[b as usize].push(id);
        }
        let l = self.linearize(id as usize);
        self.lin.push(l);
        [a, b]
    }

    fn linearize(&self, fi: usize) -> Lin {
        let [a, b] = self.fvars[fi];
        let va = &self.theta[a as usize];
        let vb = if b == NONE {
            va
        } else {
            &self.theta[b as usize]
        };
        let (l, _) = self.factors[fi].linearize_whitened(va, vb);
        let (ja, jb) = (&l.j[0], &l.j[1]);
        Lin {
            h: [ja.tr_mul(ja), jb.tr_mul(jb), ja.tr_mul(jb)],
            g: [ja.tr_mul(&l.r), jb.tr_mul(&l.r)],
        }
    }

    /// The current estimate `θ ⊕ δ` of variable `v`.
    pub fn estimate(&self, v: u32) -> Variable {
        let v = v as usize;
        self.theta[v].retract(&self.delta[v])
    }

    fn max_abs_delta(&self, v: usize) -> f64 {
        self.delta[v][..self.dims[v] as usize]
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()))
    }

    /// Fluid relinearisation: every eliminated variable with `max |δ| > threshold` gets
    /// `θ ← θ ⊕ δ`, `δ ← 0` (its estimate is unchanged), every factor touching it is
    /// relinearised, and the variables of those factors are returned (to be marked).
    pub fn relinearize(&mut self, threshold: f64) -> (Vec<u32>, usize) {
        let mut relin = Vec::new();
        for v in 0..self.keys.len() {
            if self.var_clique[v] != NONE && self.max_abs_delta(v) > threshold {
                relin.push(v as u32);
            }
        }
        self.relinearize_vars(&relin)
    }

    fn relinearize_vars(&mut self, relin: &[u32]) -> (Vec<u32>, usize) {
        self.stamp += 1;
        let st = self.stamp;
        for &v in relin {
            let v = v as usize;
            self.theta[v] = self.theta[v].retract(&self.delta[v]);
            self.delta[v] = [0.0; 3];
        }
        let mut marked = Vec::new();
        let mut done: Vec<u32> = Vec::new();
        for &v in relin {
            for i in 0..self.var_factors[v as usize].len() {
                let fi = self.var_factors[v as usize][i];
                done.push(fi);
            }
        }
        done.sort_unstable();
        done.dedup();
        for &fi in &done {
            self.lin[fi as usize] = self.linearize(fi as usize);
            // the factor lives in the clique of its first-eliminated variable (lowest rank:
            // ancestors always rank above their descendants); re-eliminating that clique and its
            // ancestors re-assembles the factor
            let [a, b] = self.fvars[fi as usize];
            let u = if b != NONE && self.rank[b as usize] < self.rank[a as usize] {
                b
            } else {
                a
            };
            if self.mark[u as usize] != st {
                self.mark[u as usize] = st;
                marked.push(u);
            }
        }
        for &v in relin {
            if self.mark[v as usize] != st {
                self.mark[v as usize] = st;
                marked.push(v);
            }
        }
        (marked, relin.len())
    }

    /// Marks every variable (full re-elimination).
    pub fn all_vars(&self) -> Vec<u32> {
        (0..self.keys.len() as u32).collect()
    }

    /// Re-eliminates the cliques of `marked` (and of new variables among them) and their
    /// ancestors, then back-substitutes. `constrained`: variables ordered last (the variables of
    /// the new factors). `reorder`: re-order the removed part by AMD (else keep the old order;
    /// only valid when no variable or variable pair is new). Returns the variables whose δ was
    /// recomputed. On a singular front the tree is left empty of the removed part and an error
    /// is returned; the caller must rebuild.
    pub fn update(
        &mut self,
        marked: &[u32],
        constrained: &[u32],
        reorder: bool,
        wildfire: f64,
        stats: &mut Stats,
    ) -> Result<Vec<u32>, SolverError> {
        self.updates += 1;
        self.stamp += 1;
        let st = self.stamp;
        // 1. remove the top
        let (rvars, orphans) = self.remove_top(marked, st);
        stats.removed_vars = rvars.len();
        stats.orphans = orphans.len();
        if rvars.is_empty() {
            return Ok(Vec::new());
        }
        // 2. order
        let order = if reorder {
            self.amd_order(&rvars, &orphans, constrained, st)?
        } else {
            let mut o = rvars.clone();
            o.sort_by_key(|&v| self.rank[v as usize]);
            o
        };
        for (j, &v) in order.iter().enumerate() {
            self.pos[v as usize] = j as u32;
        }
        // 3. symbolic: structure of each column, supernodes
        let cols = self.column_structure(&order, &orphans, st)?;
        let groups = Supernodes::merge(&cols);
        // 4. numeric, children before parents
        self.eliminate_groups(&order, &cols, &groups, st)?;
        for &v in &order {
            self.pos[v as usize] = NONE;
        }
        // 5. back-substitution
        Ok(self.back_substitute(wildfire, stats))
    }

    /// Removes the cliques on the paths from the `marked` variables to the root (stamping every
    /// variable they held with `st`). Returns the removed variables (marked ones that were in no
    /// clique included) and the orphans: the surviving children of removed cliques.
    fn remove_top(&mut self, marked: &[u32], st: u64) -> (Vec<u32>, Vec<u32>) {
        let mut rvars: Vec<u32> = Vec::new();
        let mut rcliques: Vec<u32> = Vec::new();
        for &v in marked {
            let c0 = self.var_clique[v as usize];
            if c0 == NONE {
                if self.mark[v as usize] != st {
                    self.mark[v as usize] = st;
                    rvars.push(v);
                }
                continue;
            }
            let mut c = c0;
            while c != NONE && self.cliques[c as usize].alive {
                self.cliques[c as usize].alive = false;
                rcliques.push(c);
                c = self.cliques[c as usize].parent;
            }
        }
        let mut orphans: Vec<u32> = Vec::new();
        for &c in &rcliques {
            let cl = &self.cliques[c as usize];
            for &f in &cl.frontals {
                if self.mark[f as usize] != st {
                    self.mark[f as usize] = st;
                    rvars.push(f);
                }
            }
            for &ch in &cl.children {
                if self.cliques[ch as usize].alive {
                    orphans.push(ch);
                }
            }
        }
        for &c in &rcliques {
            let cl = &mut self.cliques[c as usize];
            cl.cond = Vec::new();
            cl.cache_h = Vec::new();
            cl.cache_g = Vec::new();
            cl.y = Vec::new();
            cl.children = Vec::new();
            cl.frontals = Vec::new();
            cl.sep = Vec::new();
            self.free.push(c);
        }
        self.roots.retain(|&r| self.cliques[r as usize].alive);
        for &v in &rvars {
            self.var_clique[v as usize] = NONE;
        }
        (rvars, orphans)
    }

    /// The column structure of the re-eliminated part in elimination order `order` (whose
    /// positions are in `self.pos`): each column's later rows from the factors among the removed
    /// variables (stamped `st`), the orphans' separators and the children's structures.
    fn column_structure(
        &self,
        order: &[u32],
        orphans: &[u32],
        st: u64,
    ) -> Result<Columns, SolverError> {
        let n = order.len();
        let mut orph_at: Vec<Vec<u32>> = vec![Vec::new(); n];
        for &o in orphans {
            let a = self.cliques[o as usize]
                .sep
                .iter()
                .map(|&u| self.pos[u as usize])
                .min()
                .unwrap_or(NONE);
            if a == NONE {
                return Err(SolverError::LinearAlgebra(
                    "orphan without separator".into(),
                ));
            }
            orph_at[a as usize].push(o);
        }
        let mut structs: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut vchildren: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut seen: Vec<u32> = vec![NONE; n];
        for j in 0..n {
            let v = order[j] as usize;
            let mut s: Vec<u32> = Vec::new();
            let ju = j as u32;
            let mut add = |p: u32, s: &mut Vec<u32>| {
                if p > ju && p != NONE && seen[p as usize] != ju {
                    seen[p as usize] = ju;
                    s.push(p);
                }
            };
            for &fi in &self.var_factors[v] {
                let [a, b] = self.fvars[fi as usize];
                if self.mark[a as usize] != st || (b != NONE && self.mark[b as usize] != st) {
                    continue;
                }
                add(self.pos[a as usize], &mut s);
                if b != NONE {
                    add(self.pos[b as usize], &mut s);
                }
            }
            for &o in &orph_at[j] {
                for &u in &self.cliques[o as usize].sep {
                    add(self.pos[u as usize], &mut s);
                }
            }
            for &c in &vchildren[j] {
                for &p in &structs[c as usize] {
                    add(p, &mut s);
                }
            }
            s.sort_unstable();
            if let Some(&p) = s.first() {
                vchildren[p as usize].push(ju);
            }
            structs[j] = s;
        }
        Ok(Columns {
            orph_at,
            structs,
            vchildren,
        })
    }

    /// Eliminates each supernode of `groups` into a new clique, children before parents, links
    /// the new cliques to their children and the tree's roots, and records the new ranks.
    fn eliminate_groups(
        &mut self,
        order: &[u32],
        cols: &Columns,
        groups: &Supernodes,
        st: u64,
    ) -> Result<(), SolverError> {
        let n = order.len();
        let Columns {
            orph_at, structs, ..
        } = cols;
        let Supernodes { group_of, groups } = groups;
        let mut gorder: Vec<u32> = (0..groups.len() as u32).collect();
        gorder.sort_by_key(|&g| *groups[g as usize].last().unwrap_or(&0));
        let mut gclique: Vec<u32> = vec![NONE; groups.len()];
        let mut gchildren: Vec<Vec<u32>> = vec![Vec::new(); groups.len()];
        for (g, grp) in groups.iter().enumerate() {
            let last = *grp.last().unwrap_or(&0) as usize;
            if let Some(&p) = structs[last].first() {
                gchildren[group_of[p as usize] as usize].push(g as u32);
            }
        }
        let mut gorphans: Vec<Vec<u32>> = vec![Vec::new(); groups.len()];
        for (j, os) in orph_at.iter().enumerate() {
            for &o in os {
                gorphans[group_of[j] as usize].push(o);
            }
        }
        let mut new_cliques: Vec<u32> = Vec::with_capacity(groups.len());
        let built = self.updates;
        for &g in &gorder {
            let grp = &groups[g as usize];
            let frontals: Vec<u32> = grp.iter().map(|&j| order[j as usize]).collect();
            let last = *grp.last().unwrap_or(&0) as usize;
            let sep: Vec<u32> = structs[last].iter().map(|&p| order[p as usize]).collect();
            let mut kids: Vec<u32> = gchildren[g as usize]
                .iter()
                .map(|&cg| gclique[cg as usize])
                .collect();
            kids.extend_from_slice(&gorphans[g as usize]);
            let c = self.eliminate(frontals, sep, kids, st, built)?;
            gclique[g as usize] = c;
            new_cliques.push(c);
        }
        for &c in &new_cliques {
            let kids = self.cliques[c as usize].children.clone();
            for k in kids {
                self.cliques[k as usize].parent = c;
            }
            for i in 0..self.cliques[c as usize].frontals.len() {
                let f = self.cliques[c as usize].frontals[i] as usize;
                self.var_clique[f] = c;
            }
        }
        for (j, &v) in order.iter().enumerate() {
            self.rank[v as usize] = self.next_rank + j as u64;
        }
        self.next_rank += n as u64;
        for (g, grp) in groups.iter().enumerate() {
            let last = *grp.last().unwrap_or(&0) as usize;
            if structs[last].is_empty() {
                let c = gclique[g];
                self.cliques[c as usize].parent = NONE;
                self.roots.push(c);
            }
        }
        Ok(())
    }

    /// AMD on the removed variables (factor edges and orphan separators as cliques), then the
    /// constrained variables moved last (stable).
    fn amd_order(
        &mut self,
        rvars: &[u32],
        orphans: &[u32],
        constrained: &[u32],
        st: u64,
    ) -> Result<Vec<u32>, SolverError> {
        let n = rvars.len();
        for (i, &v) in rvars.iter().enumerate() {
            self.pos[v as usize] = i as u32;
        }
        let mut adj: Vec<Vec<u32>> = (0..n).map(|i| vec![i as u32]).collect();
        for (i, &v) in rvars.iter().enumerate() {
            for &fi in &self.var_factors[v as usize] {
                let [a, b] = self.fvars[fi as usize];
                if b == NONE {
                    continue;
                }
                let u = if a == v { b } else { a };
                if self.mark[u as usize] == st {
                    adj[i].push(self.pos[u as usize]);
                }
            }
        }
        for &o in orphans {
            let sep = &self.cliques[o as usize].sep;
            for &a in sep {
                let pa = self.pos[a as usize] as usize;
                for &b in sep {
                    if a != b {
                        adj[pa].push(self.pos[b as usize]);
                    }
                }
            }
        }
        let mut col = Vec::with_capacity(n + 1);
        let mut row: Vec<usize> = Vec::new();
        col.push(0usize);
        for a in adj.iter_mut() {
            a.sort_unstable();
            a.dedup();
            row.extend(a.iter().map(|&x| x as usize));
            col.push(row.len());
        }
        let (fwd, _) = crate::system::amd_order(n, &col, &row)?;
        for &v in rvars {
            self.pos[v as usize] = NONE;
        }
        self.stamp += 1;
        let cst = self.stamp;
        for &c in constrained {
            self.cmark[c as usize] = cst;
        }
        let mut order: Vec<u32> = Vec::with_capacity(n);
        order.extend(
            fwd.iter()
                .map(|&i| rvars[i])
                .filter(|&v| self.cmark[v as usize] != cst),
        );
        order.extend(
            fwd.iter()
                .map(|&i| rvars[i])
                .filter(|&v| self.cmark[v as usize] == cst),
        );
        Ok(order)
    }

    fn alloc_clique(&mut self, c: Clique) -> u32 {
        if let Some(id) = self.free.pop() {
            self.cliques[id as usize] = c;
            id
        } else {
            self.cliques.push(c);
            (self.cliques.len() - 1) as u32
        }
    }

    /// Assembles and eliminates one front: factors whose first-eliminated variable is a
    /// frontal, plus the children's cached factors.
    fn eliminate(
        &mut self,
        frontals: Vec<u32>,
        sep: Vec<u32>,
        kids: Vec<u32>,
        st: u64,
        built: u64,
    ) -> Result<u32, SolverError> {
        let mut off = 0usize;
        for &v in frontals.iter().chain(sep.iter()) {
            self.slot[v as usize] = off as u32;
            off += self.dims[v as usize] as usize;
        }
        let n = off;
        let nf: usize = frontals
            .iter()
            .map(|&v| self.dims[v as usize] as usize)
            .sum();
        let ns = n - nf;
        let mut front = std::mem::take(&mut self.front_buf);
        front.clear();
        front.resize(n * n, 0.0);
        let mut rhs = vec![0.0f64; n];
        for &v in &frontals {
            let pv = self.pos[v as usize];
            for &fi in &self.var_factors[v as usize] {
                let [a, b] = self.fvars[fi as usize];
                if b == NONE {
                    if a == v {
                        let l = &self.lin[fi as usize];
                        let (sa, da) = (self.slot[a as usize] as usize, self.dims[a as usize]);
                        add_block(&mut front, n, sa, sa, &l.h[0], da, da, false);
                        add_vec(&mut rhs, sa, &l.g[0], da);
                    }
                    continue;
                }
                if self.mark[a as usize] != st || self.mark[b as usize] != st {
                    continue;
                }
                let first = self.pos[a as usize].min(self.pos[b as usize]);
                if first != pv {
                    continue;
                }
                let l = &self.lin[fi as usize];
                let (sa, da) = (self.slot[a as usize] as usize, self.dims[a as usize]);
                let (sb, db) = (self.slot[b as usize] as usize, self.dims[b as usize]);
                add_block(&mut front, n, sa, sa, &l.h[0], da, da, false);
                add_block(&mut front, n, sb, sb, &l.h[1], db, db, false);
                add_block(&mut front, n, sa, sb, &l.h[2], da, db, false);
                add_block(&mut front, n, sb, sa, &l.h[2], db, da, true);
                add_vec(&mut rhs, sa, &l.g[0], da);
                add_vec(&mut rhs, sb, &l.g[1], db);
            }
        }
        for &k in &kids {
            let kc = &self.cliques[k as usize];
            let m = kc.ns;
            let mut rows: Vec<usize> = Vec::with_capacity(m);
            for &u in &kc.sep {
                let s = self.slot[u as usize] as usize;
                for q in 0..self.dims[u as usize] as usize {
                    rows.push(s + q);
                }
            }
            // extend-add of the lower triangle only (the elimination reads the lower front)
            let max_row = rows.iter().copied().max().unwrap_or(0);
            if rows.len() != m || max_row >= n || kc.cache_h.len() != m * m {
                return Err(SolverError::LinearAlgebra("cached factor layout".into()));
            }
            for (jj, &cj) in rows.iter().enumerate() {
                let src = &kc.cache_h[jj * m..(jj + 1) * m];
                for ii in jj..m {
                    // SAFETY: ii < m = src.len(); rows[ii], cj <= max_row < n (asserted above),
                    // so r * n + c < n * n = front.len().
                    unsafe {
                        let ri = *rows.get_unchecked(ii);
                        let (r, c) = if ri >= cj { (ri, cj) } else { (cj, ri) };
                        *front.get_unchecked_mut(c * n + r) += *src.get_unchecked(ii);
                    }
                }
                rhs[cj] += kc.cache_g[jj];
            }
        }
        for &v in frontals.iter().chain(sep.iter()) {
            self.slot[v as usize] = NONE;
        }
        if let Err(index) = partial_cholesky(&mut front, n, nf, &mut rhs) {
            let mut o = 0usize;
            let mut key = self.keys[frontals[0] as usize];
            for &v in &frontals {
                let d = self.dims[v as usize] as usize;
                if index < o + d {
                    key = self.keys[v as usize];
                    break;
                }
                o += d;
            }
            return Err(singular(key));
        }
        let cond = front[..n * nf].to_vec();
        if cond.iter().any(|x| !x.is_finite()) {
            return Err(singular(self.keys[frontals[0] as usize]));
        }
        // the lower triangle is what the parent's extend-add reads
        let mut cache_h = Vec::with_capacity(ns * ns);
        for j in 0..ns {
            cache_h.extend_from_slice(&front[(nf + j) * n + nf..(nf + j + 1) * n]);
        }
        self.front_buf = front;
        let y = rhs[..nf].to_vec();
        let cache_g = rhs[nf..].to_vec();
        let c = Clique {
            frontals,
            sep,
            parent: NONE,
            children: kids,
            nf,
            ns,
            cond,
            y,
            cache_h,
            cache_g,
            built,
            alive: true,
        };
        Ok(self.alloc_clique(c))
    }

    /// Wildfire back-substitution from the roots: a clique is re-solved when it is fresh or a
    /// separator variable changed by more than `wildfire` in this pass.
    fn back_substitute(&mut self, wildfire: f64, stats: &mut Stats) -> Vec<u32> {
        self.stamp += 1;
        let pass = self.stamp;
        let mut updated = Vec::new();
        let mut stack: Vec<u32> = self.roots.clone();
        let mut ds: Vec<f64> = Vec::new();
        let mut x: Vec<f64> = Vec::new();
        while let Some(c) = stack.pop() {
            let cl = &self.cliques[c as usize];
            let fresh = cl.built == self.updates;
            if !fresh && !cl.sep.iter().any(|&u| self.changed[u as usize] == pass) {
                continue;
            }
            stats.solved_cliques += 1;
            let (nf, ns) = (cl.nf, cl.ns);
            let n = nf + ns;
            ds.clear();
            for &u in &cl.sep {
                let d = self.dims[u as usize] as usize;
                ds.extend_from_slice(&self.delta[u as usize][..d]);
            }
            // x = −y − Bᵀ δ_S, then Lᵀ δ_F = x
            x.clear();
            x.extend(cl.y.iter().map(|v| -v));
            for (q, xq) in x.iter_mut().enumerate() {
                let col = &cl.cond[q * n + nf..(q + 1) * n];
                let mut acc = 0.0;
                for (b, d) in col.iter().zip(ds.iter()) {
                    acc += b * d;
                }
                *xq -= acc;
            }
            if nf <= SMALL_FRONT {
                // Lᵀ x = rhs by hand: column i of L (rows i..nf) is contiguous in `cond`
                for i in (0..nf).rev() {
                    let col = &cl.cond[i * n..i * n + nf];
                    let mut acc = x[i];
                    for k in i + 1..nf {
                        acc -= col[k] * x[k];
                    }
                    x[i] = acc / col[i];
                }
            } else {
                let l = MatRef::from_column_major_slice(&cl.cond, n, nf);
                let l = l.submatrix(0, 0, nf, nf);
                solve_upper_triangular_in_place(
                    l.transpose(),
                    MatMut::from_column_major_slice_mut(&mut x, nf, 1),
                    Par::Seq,
                );
            }
            let mut o = 0usize;
            for &v in &cl.frontals {
                let d = self.dims[v as usize] as usize;
                let old = &mut self.delta[v as usize];
                let mut diff = 0.0f64;
                for q in 0..d {
                    diff = diff.max((old[q] - x[o + q]).abs());
                    old[q] = x[o + q];
                }
                if diff > wildfire {
                    self.changed[v as usize] = pass;
                }
                if diff > 0.0 {
                    updated.push(v);
                }
                o += d;
            }
            stack.extend_from_slice(&cl.children);
        }
        updated
    }
}

#[allow(clippy::too_many_arguments)]
fn add_block(
    front: &mut [f64],
    n: usize,
    r0: usize,
    c0: usize,
    m: &Matrix3<f64>,
    rows: u8,
    cols: u8,
    transpose: bool,
) {
    for q in 0..cols as usize {
        let col = &mut front[(c0 + q) * n + r0..];
        for p in 0..rows as usize {
            col[p] += if transpose { m[(q, p)] } else { m[(p, q)] };
        }
    }
}

fn add_vec(rhs: &mut [f64], o: usize, g: &Vector3<f64>, d: u8) {
    for p in 0..d as usize {
        rhs[o + p] += g[p];
    }
}

/// Eliminates the first `nf` columns of the symmetric `n × n` front (lower triangle used):
/// `L = chol(H_FF)`, `B = H_SF L⁻ᵀ`, `H_SS −= B Bᵀ` (lower), `y = L⁻¹ g_F`, `g_S −= B y`.
/// Returns the failing pivot (scalar index) if `H_FF` is not positive definite.
fn partial_cholesky(front: &mut [f64], n: usize, nf: usize, rhs: &mut [f64]) -> Result<(), usize> {
    let ns = n - nf;
    let m = MatMut::from_column_major_slice_mut(front, n, n);
    let (top, bottom) = m.split_at_row_mut(nf);
    let (mut l, _) = top.split_at_col_mut(nf);
    let mut buf = MemBuffer::new(cholesky_in_place_scratch::<f64>(
        nf,
        Par::Seq,
        Default::default(),
    ));
    match cholesky_in_place(
        l.rb_mut(),
        Default::default(),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    ) {
        Ok(_) => {}
        Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
            return Err(index);
        }
    }
    let (mut b, s) = bottom.split_at_col_mut(nf);
    let (rf, rs) = rhs.split_at_mut(nf);
    let mut yf = MatMut::from_column_major_slice_mut(rf, nf, 1);
    solve_lower_triangular_in_place(l.rb(), yf.rb_mut(), Par::Seq);
    if ns == 0 {
        return Ok(());
    }
    solve_lower_triangular_in_place(l.rb(), b.rb_mut().transpose_mut(), Par::Seq);
    tri_matmul(
        s,
        BlockStructure::TriangularLower,
        Accum::Add,
        b.rb(),
        BlockStructure::Rectangular,
        b.rb().transpose(),
        BlockStructure::Rectangular,
        -1.0,
        Par::Seq,
    );
    matmul(
        MatMut::from_column_major_slice_mut(rs, ns, 1),
        Accum::Add,
        b.rb(),
        yf.rb(),
        -1.0,
        Par::Seq,
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Point2, Pose2};
    use crate::noise::Gaussian;
    use nalgebra::DMatrix;

    /// Dense `H`, `g` of the tree's linearised factors (variables in id order).
    fn dense(t: &BayesTree) -> (DMatrix<f64>, Vec<usize>, nalgebra::DVector<f64>) {
        let mut off = Vec::new();
        let mut n = 0;
        for &d in &t.dims {
            off.push(n);
            n += d as usize;
        }
        let mut h = DMatrix::zeros(n, n);
        let mut g = nalgebra::DVector::zeros(n);
        for (fi, l) in t.lin.iter().enumerate() {
            let [a, b] = t.fvars[fi];
            let (oa, da) = (off[a as usize], t.dims[a as usize] as usize);
            for p in 0..da {
                g[oa + p] += l.g[0][p];
                for q in 0..da {
                    h[(oa + p, oa + q)] += l.h[0][(p, q)];
                }
            }
            if b != NONE {
                let (ob, db) = (off[b as usize], t.dims[b as usize] as usize);
                for p in 0..db {
                    g[ob + p] += l.g[1][p];
                    for q in 0..db {
                        h[(ob + p, ob + q)] += l.h[1][(p, q)];
                    }
                }
                for p in 0..da {
                    for q in 0..db {
                        h[(oa + p, ob + q)] += l.h[2][(p, q)];
                        h[(ob + q, oa + p)] += l.h[2][(p, q)];
                    }
                }
            }
        }
        (h, off, g)
    }

    /// Tiny deterministic generator (the test needs no statistical quality).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    fn check(t: &BayesTree, tol: f64) {
        let (h, off, g) = dense(t);
        let chol = h.clone().cholesky().expect("H positive definite");
        let d = chol.solve(&(-&g));
        let cov = chol.inverse();
        let vars: Vec<u32> = (0..t.num_vars() as u32).collect();
        let m = t.marginals(&vars).unwrap();
        for v in 0..t.num_vars() {
            let (o, dim) = (off[v], t.dims[v] as usize);
            for p in 0..dim {
                let e = (t.delta[v][p] - d[o + p]).abs();
                assert!(e <= tol * (1.0 + d[o + p].abs()), "delta {v}/{p}: {e}");
            }
            let c = cov.view((o, o), (dim, dim)).into_owned();
            assert!((&m[v] - &c).norm() <= tol * c.norm(), "marginal {v}");
        }
    }

    /// Random pose graph with landmarks fed in small batches; after every update δ equals the
    /// dense solve of `H δ = −g` and every marginal equals the block of `H⁻¹` (wildfire 0).
    #[test]
    fn tree_matches_dense_solve_and_inverse() {
        for seed in 1..6u64 {
            let mut rng = Lcg(seed);
            let mut t = BayesTree::new();
            let odo = Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap();
            let det = Gaussian::from_sigmas(&[0.05, 0.2]).unwrap();
            let mut poses = vec![Pose2::identity()];
            t.add_variable(Key::pose(0), Variable::Pose2(Pose2::new(0.1, -0.1, 0.05)));
            let ids = t.add_factor(Factor::prior_pose2(
                Key::pose(0),
                Pose2::identity(),
                Gaussian::from_sigmas(&[1e-2, 1e-2, 1e-3]).unwrap(),
            ));
            let mut stats = Stats::default();
            t.update(&[ids[0]], &[ids[0]], true, 0.0, &mut stats)
                .unwrap();
            let mut n_lm = 0u64;
            for i in 1..60u64 {
                let z = Pose2::new(1.0, 0.2 * (rng.next() - 0.5), 0.8 * (rng.next() - 0.5));
                let p = poses[i as usize - 1].compose(&z);
                poses.push(p);
                let noisy = p.retract(&Vector3::new(
                    0.3 * rng.next(),
                    0.3 * rng.next(),
                    0.2 * rng.next(),
                ));
                t.add_variable(Key::pose(i), Variable::Pose2(noisy));
                let mut fs = vec![Factor::between_pose2(
                    Key::pose(i - 1),
                    Key::pose(i),
                    z,
                    odo,
                )];
                if i > 4 && rng.next() < 0.3 {
                    let j = (rng.next() * (i - 2) as f64) as u64;
                    fs.push(Factor::between_pose2(
                        Key::pose(j),
                        Key::pose(i),
                        poses[j as usize].between(&p),
                        odo,
                    ));
                }
                if rng.next() < 0.2 {
                    let l = Key::landmark(n_lm);
                    n_lm += 1;
                    let q = Point2::new(2.0, 1.0);
                    let w = p.transform_from(&q);
                    t.add_variable(
                        l,
                        Variable::Point2 {
                            x: w.x + 0.1,
                            y: w.y,
                        },
                    );
                    fs.push(Factor::range_bearing(
                        Key::pose(i),
                        l,
                        q.y.atan2(q.x),
                        q.norm(),
                        det,
                    ));
                    let k = Key::pose((rng.next() * i as f64) as u64);
                    let qk = poses[k.index() as usize].transform_to(&w);
                    fs.push(Factor::pose_point(k, l, qk, det));
                }
                let mut marked = Vec::new();
                for f in fs {
                    let [a, b] = t.add_factor(f);
                    marked.push(a);
                    if b != NONE {
                        marked.push(b);
                    }
                }
                marked.sort_unstable();
                marked.dedup();
                let constrained = marked.clone();
                if i % 7 == 0 {
                    let (m, _) = t.relinearize(0.05);
                    marked.extend(m);
                    marked.sort_unstable();
                    marked.dedup();
                }
                t.update(&marked, &constrained, true, 0.0, &mut stats)
                    .unwrap();
                check(&t, 1e-8);
            }
            // re-elimination without re-ordering keeps the solution exact
            let (m, _) = t.relinearize(0.0);
            t.update(&m, &[], false, 0.0, &mut stats).unwrap();
            check(&t, 1e-8);
        }
    }

    #[test]
    fn singular_front_is_a_typed_error() {
        let mut t = BayesTree::new();
        t.add_variable(Key::pose(0), Variable::Pose2(Pose2::identity()));
        t.add_variable(Key::landmark(0), Variable::Point2 { x: 0.0, y: 0.0 });
        t.add_factor(Factor::prior_pose2(
            Key::pose(0),
            Pose2::identity(),
            Gaussian::from_sigmas(&[0.1, 0.1, 0.1]).unwrap(),
        ));
        // a range-bearing factor at zero range has a zero Jacobian: the landmark is free
        t.add_factor(Factor::range_bearing(
            Key::pose(0),
            Key::landmark(0),
            0.0,
            1.0,
            Gaussian::from_sigmas(&[0.1, 0.1]).unwrap(),
        ));
        let all = t.all_vars();
        let e = t.update(&all, &[], true, 0.0, &mut Stats::default());
        assert!(matches!(e, Err(SolverError::Singular { .. })), "{e:?}");
    }
}
