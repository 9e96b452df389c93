//! What a picture of the planar plant is made of at one state: the joints of each arm, the two
//! ends of each cylinder and the corners of the object, from the plant's own kinematics (for
//! animations; the figures draw these points and compute nothing).
//!
//! The cylinders are drawn on their triangle mounts (SPEC, actuator mounting): at joint j, side b
//! (length b_j) lies along link j and side a (length a_j) on the body before it, at the angle γ_j
//! = κ_j + s q_j between them, so the distance between the two ends is the cylinder length
//! L_j(γ_j) = √(a² + b² − 2ab cos γ) and L − L(γ_lo) is the piston position.

use nalgebra::Vector3;

use crate::error::Result;
use crate::model::Plant;
use crate::{MAX_CYL, MAX_ROBOTS};

/// The plant's drawing at one state (m, world axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drawing {
    /// Number of robots.
    pub n: usize,
    /// Per robot: the base, joints 2 and 3, and the end effector.
    pub joints: [[[f64; 2]; 4]; MAX_ROBOTS],
    /// Per cylinder: the end on the body before the joint (side a) and the end on the link (side b).
    pub cylinders: [[[f64; 2]; 2]; MAX_CYL],
    /// Per cylinder: its length fully retracted, L(γ_lo) (the barrel a figure draws).
    pub retracted: [f64; MAX_CYL],
    /// The object's corners, counter-clockwise from the lower left (its drawn width and height).
    pub object: [[f64; 2]; 4],
}

impl Plant {
    /// The drawing at the object pose `pose` (the arms' joint angles from the closed chain's
    /// inverse kinematics, as the plant's own terms have them).
    pub fn drawing(&self, pose: &Vector3<f64>) -> Result<Drawing> {
        let terms = self.robot_terms(pose, &Vector3::zeros())?;
        let mut d = Drawing { n: self.n_robots(), joints: [[[0.0; 2]; 4]; MAX_ROBOTS], cylinders: [[[0.0; 2]; 2]; MAX_CYL], retracted: [0.0; MAX_CYL], object: [[0.0; 2]; 4] };
        for (i, r) in self.robots.iter().enumerate() {
            let q = terms[i].q;
            let th = r.arm.link_angles(&q);
            let mut p = r.arm.base;
            d.joints[i][0] = p;
            for j in 0..3 {
                let (s, c) = th[j].sin_cos();
                // the cylinder of joint j: side b along link j, side a at γ from it on the body before
                let act = &r.actuators[j];
                let gamma = act.gamma_lo - act.q_lo + act.sign * q[j];
                let phi_a = th[j] - act.sign * gamma;
                let k = 3 * i + j;
                d.cylinders[k] = [[p[0] + act.mount_a * phi_a.cos(), p[1] + act.mount_a * phi_a.sin()], [p[0] + act.mount_b * c, p[1] + act.mount_b * s]];
                d.retracted[k] = act.len_lo;
                p = [p[0] + r.arm.l[j] * c, p[1] + r.arm.l[j] * s];
                d.joints[i][j + 1] = p;
            }
        }
        let (w, h) = (self.config.object.width / 2.0, self.config.object.height / 2.0);
        let (s, c) = pose[2].sin_cos();
        for (k, (cx, cy)) in [(-w, -h), (w, -h), (w, h), (-w, h)].into_iter().enumerate() {
            d.object[k] = [pose[0] + c * cx - s * cy, pose[1] + s * cx + c * cy];
        }
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::magnum;

    fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    }

    #[test]
    fn the_drawing_is_the_plants_geometry() {
        let plant = Plant::new(&magnum()).unwrap();
        let u = [0.0; 6];
        for pose in [Vector3::new(1.15, -0.35, 0.0), Vector3::new(1.1, -0.5, 0.08), Vector3::new(1.2, -0.2, -0.05)] {
            let d = plant.drawing(&pose).unwrap();
            let mut x = plant.static_state(&pose, &Vector3::zeros(), false).unwrap();
            x[3..6].fill(0.0);
            let o = plant.outputs(&x, &u).unwrap();
            for (i, r) in plant.robots.iter().enumerate() {
                assert_eq!(d.joints[i][0], r.arm.base);
                for j in 0..3 {
                    assert!((dist(d.joints[i][j], d.joints[i][j + 1]) - r.arm.l[j]).abs() < 1e-12, "link lengths");
                }
                // the end effector is the arm's forward kinematics, at the grasp on the object's face
                let fk = r.arm.fk(&o.q[i]);
                assert!(dist(d.joints[i][3], [fk[0], fk[1]]) < 1e-12);
                let side = if r.arm.sign > 0.0 { 0 } else { 1 };
                let face = [(d.object[side][0] + d.object[3 - side][0]) / 2.0, (d.object[side][1] + d.object[3 - side][1]) / 2.0];
                assert!(dist(d.joints[i][3], face) < 1e-9, "robot {i} holds the object at the centre of its face");
                for j in 0..3 {
                    let k = 3 * i + j;
                    let [a, b] = d.cylinders[k];
                    assert!((dist(a, d.joints[i][j]) - r.actuators[j].mount_a).abs() < 1e-12);
                    assert!((dist(b, d.joints[i][j]) - r.actuators[j].mount_b).abs() < 1e-12);
                    // the drawn cylinder's extension is the model's piston position
                    let x_drawn = dist(a, b) - d.retracted[k];
                    assert!((x_drawn - o.x_piston[k]).abs() < 1e-12, "cylinder {k}: drawn {x_drawn} vs model {}", o.x_piston[k]);
                }
            }
            let (w, h) = (plant.config.object.width, plant.config.object.height);
            assert!((dist(d.object[0], d.object[1]) - w).abs() < 1e-12 && (dist(d.object[1], d.object[2]) - h).abs() < 1e-12);
        }
    }

    #[test]
    fn side_a_is_fixed_on_the_body_before_the_joint() {
        // turning joint j alone moves side b with link j and leaves side a where the body before it is
        let plant = Plant::new(&magnum()).unwrap();
        let (a, b) = (plant.drawing(&Vector3::new(1.15, -0.35, 0.0)).unwrap(), plant.drawing(&Vector3::new(1.15, -0.35, 0.1)).unwrap());
        for i in 0..2 {
            // the base does not move: the first cylinder's side-a end stays put
            assert!(dist(a.cylinders[3 * i][0], b.cylinders[3 * i][0]) < 1e-12, "robot {i}");
            assert!(dist(a.cylinders[3 * i][1], b.cylinders[3 * i][1]) > 1e-4, "robot {i}: side b turns with link 1");
        }
    }
}
