//! The kernel's one error type: everything the kernel can refuse, with a
//! message a host can show as it is.

use core::fmt;

/// Why the kernel refused a request. The kernel never panics on scene data;
/// what it cannot do it says with one of these.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Error {
    /// A bootstrap was asked to draw no candidate path at all.
    NoCandidates,
    /// None of `candidates` independent paths carried light (f* > 0 and
    /// finite): the camera sees no emitter within the path-length limit, or
    /// light-carrying paths are too rare for that many candidates.
    NoLightCarryingPath {
        /// How many independent paths were drawn.
        candidates: u64,
    },
    /// A camera's position and target coincide, or a value is not finite.
    CameraDirection,
    /// A camera's `up` is parallel to its viewing direction.
    CameraUpParallelToView,
    /// A camera's vertical field of view is outside (0°, 180°).
    CameraFieldOfView,
    /// A camera with zero width or height.
    CameraResolution,
    /// A chain configuration's longest path (`max_segments`) is 0 or more
    /// segments than the chain's path capacity N holds. Refused rather than
    /// cut: the generators would stop at N segments while the densities
    /// allow more, a silently biased picture.
    PathCapacity {
        /// The configuration's `max_segments`.
        max_segments: u64,
        /// The chain's capacity N.
        capacity: u64,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NoCandidates => write!(f, "the bootstrap needs at least one candidate path"),
            Error::NoLightCarryingPath { candidates } => write!(
                f,
                "none of {candidates} bootstrap paths carried light: the camera sees no emitter \
                 (directly or via the scene) within the path-length limit, or such paths are \
                 too rare for that many candidates"
            ),
            Error::CameraDirection => write!(
                f,
                "the camera's position and look-at point coincide or are not finite"
            ),
            Error::CameraUpParallelToView => {
                write!(
                    f,
                    "the camera's up vector is parallel to its viewing direction"
                )
            }
            Error::CameraFieldOfView => {
                write!(
                    f,
                    "the camera's field of view must be between 0 and 180 degrees"
                )
            }
            Error::CameraResolution => {
                write!(f, "the image needs a width and height of at least 1")
            }
            Error::PathCapacity {
                max_segments,
                capacity,
            } => write!(
                f,
                "a longest path of {max_segments} segments does not fit chains that hold \
                 paths of 1 to {capacity} segments"
            ),
        }
    }
}

impl core::error::Error for Error {}
