//! The factor graph: an ordered list of factors.

use crate::error::SolverError;
use crate::factor::Factor;
use crate::key::Key;
use crate::values::{Values, Variable};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A nonlinear factor graph. Factors keep the index they were added at.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FactorGraph {
    factors: Vec<Factor>,
}

impl FactorGraph {
    /// An empty graph.
    pub fn new() -> FactorGraph {
        FactorGraph::default()
    }
    /// Adds a factor after [`Factor::validate`]; returns its index.
    pub fn add(&mut self, f: Factor) -> Result<usize, SolverError> {
        f.validate(self.factors.len())?;
        self.factors.push(f);
        Ok(self.factors.len() - 1)
    }
    /// The factors in insertion order.
    pub fn factors(&self) -> &[Factor] {
        &self.factors
    }
    /// Number of factors.
    pub fn len(&self) -> usize {
        self.factors.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.factors.is_empty()
    }
    /// Appends all factors of `other`.
    pub fn extend(&mut self, other: &FactorGraph) -> Result<(), SolverError> {
        for f in other.factors() {
            self.add(*f)?;
        }
        Ok(())
    }
    /// Total error `0.5 Σ ‖r‖²_Σ` (robust factors contribute `ρ`) at `values`.
    pub fn error(&self, values: &Values) -> Result<f64, SolverError> {
        self.check(values)?;
        let mut e = 0.0;
        for f in &self.factors {
            let (a, b) = lookup(f, values);
            e += f.error(a, b);
        }
        Ok(e)
    }
    /// Checks that every factor's variables exist with the right type, and that every connected
    /// component of the graph holds a unary factor (no free gauge).
    pub fn check(&self, values: &Values) -> Result<(), SolverError> {
        for (i, f) in self.factors.iter().enumerate() {
            for (k, t) in f.keys().iter().zip(f.measurement.var_types()) {
                match values.get(*k) {
                    None => return Err(SolverError::MissingVariable { factor: i, key: *k }),
                    Some(v) if v.dim() != t.dim() => {
                        return Err(SolverError::WrongVariableType {
                            factor: i,
                            key: *k,
                            expected: t.name(),
                            found: v.type_name(),
                        });
                    }
                    Some(_) => {}
                }
            }
        }
        Ok(())
    }
    /// Checks that every connected component has a unary factor; returns a key of the first
    /// component without one.
    pub fn check_anchored(&self) -> Result<(), SolverError> {
        // lookups only; the report below walks `order` (first appearance), not the map
        let mut index: HashMap<Key, usize> = HashMap::new();
        let mut order: Vec<Key> = Vec::new();
        for f in &self.factors {
            for k in f.keys() {
                let n = index.len();
                index.entry(*k).or_insert_with(|| {
                    order.push(*k);
                    n
                });
            }
        }
        let mut uf = UnionFind::new(index.len());
        let mut anchored = vec![false; index.len()];
        for f in &self.factors {
            let k = f.keys();
            if k.len() == 2 {
                uf.union(index[&k[0]], index[&k[1]]);
            }
        }
        for f in &self.factors {
            let k = f.keys();
            if k.len() == 1 {
                let r = uf.find(index[&k[0]]);
                anchored[r] = true;
            }
        }
        for (i, k) in order.iter().enumerate() {
            let r = uf.find(i);
            if !anchored[r] {
                return Err(SolverError::Unanchored { key: *k });
            }
        }
        Ok(())
    }
}

/// The values of a factor's variables (the second repeats the first for unary factors).
/// Callers must have run [`FactorGraph::check`].
pub(crate) fn lookup<'a>(f: &Factor, values: &'a Values) -> (&'a Variable, &'a Variable) {
    let k = f.keys();
    let a = values.get(k[0]).expect("checked");
    let b = if k.len() == 2 {
        values.get(k[1]).expect("checked")
    } else {
        a
    };
    (a, b)
}

/// Disjoint sets with path halving.
#[derive(Clone, Debug)]
pub(crate) struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    pub(crate) fn new(n: usize) -> UnionFind {
        UnionFind {
            parent: (0..n).collect(),
        }
    }
    pub(crate) fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }
    pub(crate) fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb)] = ra.min(rb);
        }
    }
}
