//! Layout of the flat plant state vector.
//!
//! `[x_o, y_o, ψ_o, ẋ_o, ẏ_o, ψ̇_o, p_in[0..nc], p_out[0..nc], z[0..nc]]`, with
//! cylinders numbered robot-major (cylinder 3 i + j is joint j of robot i).
//! The bristle states z are always present (zero rate unless LuGre is on).
//! With valve spool dynamics (`hydraulics.valve_tau` > 0) a spool block
//! `x_sp[0..nc]` (V of equivalent input) follows z at the end; without it the
//! vector is exactly the one above.

/// Offsets of the blocks of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// Number of robots.
    pub n_robots: usize,
    /// Number of cylinders (3 per robot).
    pub n_cyl: usize,
    /// Whether the spool block `x_sp` is present (valve dynamics on).
    pub spool: bool,
}

impl StateLayout {
    /// Layout for `n_robots` robots, with a spool block if `spool`.
    pub fn new(n_robots: usize, spool: bool) -> Self {
        StateLayout { n_robots, n_cyl: 3 * n_robots, spool }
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
    /// Offset of the spool positions x_sp (V), if the valves have dynamics.
    pub fn spool(&self) -> Option<usize> {
        if self.spool {
            Some(6 + 3 * self.n_cyl)
        } else {
            None
        }
    }
    /// Total number of states.
    pub fn len(&self) -> usize {
        6 + if self.spool { 4 } else { 3 } * self.n_cyl
    }
    /// Whether the layout is empty (never, kept for clippy).
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Human-readable state names, e.g. `p_in[4]`, `x_sp[2]`.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = ["x_o", "y_o", "psi_o", "xdot_o", "ydot_o", "psidot_o"].iter().map(|s| s.to_string()).collect();
        let blocks: &[&str] = if self.spool { &["p_in", "p_out", "z", "x_sp"] } else { &["p_in", "p_out", "z"] };
        for blk in blocks {
            for k in 0..self.n_cyl {
                v.push(format!("{blk}[{k}]"));
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spool_block_is_appended_and_offsets_are_unchanged() {
        let a = StateLayout::new(2, false);
        let b = StateLayout::new(2, true);
        assert_eq!((a.p_in(), a.p_out(), a.z()), (b.p_in(), b.p_out(), b.z()));
        assert_eq!(a.len(), 24);
        assert_eq!(a.spool(), None);
        assert_eq!(b.len(), 30);
        assert_eq!(b.spool(), Some(24));
        assert_eq!(a.names()[..], b.names()[..24]);
        assert_eq!(b.names()[24], "x_sp[0]");
        assert_eq!(b.names()[29], "x_sp[5]");
        assert_eq!(b.names().len(), b.len());
    }
}
