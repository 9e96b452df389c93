//! Analysis of closed-loop runs: the thesis's Lyapunov functions evaluated at recorded states.

pub mod lyapunov;
