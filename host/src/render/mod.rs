//! Rendering: from a scene and [`RenderSettings`] to an image and a
//! [`Report`].
//!
//! * [`methods`], the method table: the one place where a [`Method`] and
//!   its settings become a render;
//! * [`path_traced`] and [`metropolis`], the drivers, which spread the
//!   kernel's estimators over threads reproducibly;
//! * [`film`], what the drivers accumulate into;
//! * [`settings`], [`controls`] and [`report`]: what a render is asked to
//!   do, how its caller steers it while it runs, and what it says when done.

pub mod controls;
pub mod film;
pub mod methods;
pub mod metropolis;
pub mod part;
pub mod path_traced;
pub mod report;
pub mod settings;
pub mod shard;

pub use controls::{Checkpoint, Controls};
pub use methods::{Lanes, Rendered, render};
pub use path_traced::{PathTracedSettings, PathTracedStats, render_path_traced};
pub use report::Report;
pub use settings::{
    BlendWeights, BootstrapSamples, Budget, Estimator, Independent, Levels, MAX_CHAINS, Method,
    MetropolisOptions, OptionConflict, PerturbationRule, PerturbationShare, RenderSettings, Space,
    SwapSchedule,
};
