//! Layout of the flat plant state vector.
//!
//! `[x_o, y_o, ψ_o, ẋ_o, ẏ_o, ψ̇_o, p_in[0..nc], p_out[0..nc], z[0..nc]]`, with
//! cylinders numbered robot-major (cylinder 3 i + j is joint j of robot i).
//! The bristle states z are always present (zero rate unless LuGre is on).

/// Offsets of the blocks of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// Number of robots.
    pub n_robots: usize,
    /// Number of cylinders (3 per robot).
    pub n_cyl: usize,
}

impl StateLayout {
    /// Layout for `n_robots` robots.
    pub fn new(n_robots: usize) -> Self {
        StateLayout { n_robots, n_cyl: 3 * n_robots }
    }
    /// Offset of the object pose X (3 entries).
    pub const POSE: usize = 0;
    /// Offset of the object velocity Ẋ (3 entries).
    pub const VEL: usize = 3;
    /// Offset of the blind-side pressures.
    pub fn p_in(&self) -> usize {
        6
    }
    /// Offset of the rod-side pressures.
    pub fn p_out(&self) -> usize {
        6 + self.n_cyl
    }
    /// Offset of the LuGre bristle states.
    pub fn z(&self) -> usize {
        6 + 2 * self.n_cyl
    }
    /// Total number of states.
    pub fn len(&self) -> usize {
        6 + 3 * self.n_cyl
    }
    /// Whether the layout is empty (never, kept for clippy).
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Human-readable state names, e.g. `p_in[4]`.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = ["x_o", "y_o", "psi_o", "xdot_o", "ydot_o", "psidot_o"].iter().map(|s| s.to_string()).collect();
        for blk in ["p_in", "p_out", "z"] {
            for k in 0..self.n_cyl {
                v.push(format!("{blk}[{k}]"));
            }
        }
        v
    }
}
