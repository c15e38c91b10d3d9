//! Path-tracing throughput (`tempera bench`): paths per second at each
//! thread count, which shows how the renderer scales with cores.

use crate::Result;
use crate::render::{Budget, Controls, Method, RenderSettings, render};
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tempera_kernel::SceneQuery;

/// One measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Throughput {
    pub threads: usize,
    pub paths: u64,
    pub paths_per_second: f64,
}

/// Path traces `scene` for `seconds` at each thread count in turn, handing
/// each measurement to `row` as soon as it is made; a stop ends the series
/// after the measurement it cut short.
pub fn measure<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    threads: &[usize],
    seconds: f64,
    max_length: u32,
    stop: &AtomicBool,
    row: &mut dyn FnMut(Throughput),
) -> Result<()> {
    for &t in threads {
        let settings = RenderSettings {
            budget: Budget::Time(Duration::from_secs_f64(seconds)),
            max_length,
            ..RenderSettings::new(Method::Pt, t)
        };
        let rendered = render(scene, None, &settings, Controls::new(stop))?;
        let paths = rendered.report.work();
        row(Throughput {
            threads: t,
            paths,
            paths_per_second: paths as f64 / rendered.report.elapsed().as_secs_f64().max(1e-9),
        });
        if rendered.interrupted {
            break;
        }
    }
    Ok(())
}
