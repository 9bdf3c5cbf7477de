//! Measuring commands built on the renderer: `dofray converge`.

pub mod converge;
