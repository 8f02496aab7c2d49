//! Typed variable keys: a symbol character and an index, as GTSAM's `Symbol`.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Identifies one variable of a factor graph: a symbol (`'x'` robot pose, `'w'` inferred
/// waypoint, `'l'` landmark, or any other ASCII letter) and an index.
///
/// Keys order by symbol, then index, so iteration over a [`crate::Values`] is deterministic.
///
/// ```
/// # use nlslam_solver::Key;
/// let k = Key::pose(12);
/// assert_eq!(k.to_string(), "x12");
/// assert_eq!(k.symbol(), 'x');
/// assert_eq!(k.index(), 12);
/// ```
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Key(u64);

const INDEX_BITS: u32 = 56;
const INDEX_MASK: u64 = (1 << INDEX_BITS) - 1;

impl Key {
    /// A key from a symbol (ASCII) and an index (< 2^56). Non-ASCII symbols are replaced by `'?'`
    /// and indices are truncated to 56 bits.
    pub fn new(symbol: char, index: u64) -> Key {
        let s = if symbol.is_ascii() {
            symbol as u64
        } else {
            b'?' as u64
        };
        Key((s << INDEX_BITS) | (index & INDEX_MASK))
    }
    /// Robot pose `x_i` (SE(2)).
    pub fn pose(index: u64) -> Key {
        Key::new('x', index)
    }
    /// Language-inferred waypoint `w_j` (SE(2)).
    pub fn waypoint(index: u64) -> Key {
        Key::new('w', index)
    }
    /// Landmark `l_k` (R²), observed or language-inferred.
    pub fn landmark(index: u64) -> Key {
        Key::new('l', index)
    }
    /// The symbol character.
    pub fn symbol(self) -> char {
        ((self.0 >> INDEX_BITS) as u8) as char
    }
    /// The index.
    pub fn index(self) -> u64 {
        self.0 & INDEX_MASK
    }
    /// The raw 64-bit value (symbol in the top byte, as GTSAM).
    pub fn raw(self) -> u64 {
        self.0
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.symbol(), self.index())
    }
}

impl fmt::Debug for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{self}")
    }
}
