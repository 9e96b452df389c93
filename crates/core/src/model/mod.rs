//! The plant model (thesis Ch. 2, SPEC §3).

pub mod arm;
pub mod closed_chain;
pub mod contact;
pub mod drawing;
pub mod evaluation;
pub mod friction;
pub mod grasp;
pub mod hydraulics;
pub mod kinematics;
pub mod object;
pub mod plant;
pub mod plant_model;
pub mod rig;
pub mod spd3;
pub mod state;

pub use arm::ArmParams;
pub use evaluation::PlantEval;
pub use closed_chain::{ChainForce, ChainTerms, RobotTerms, TermsNeed};
pub use drawing::Drawing;
pub use friction::Friction;
pub use hydraulics::{Actuator, Hydraulics};
pub use kinematics::Arm3R;
pub use crate::signal::Outputs;
pub use plant::{CylinderTerms, Plant};
pub use plant_model::PlantModel;
pub use rig::{RigConfig, RigPlant};
pub use spd3::solve_spd3;
pub use state::StateLayout;
