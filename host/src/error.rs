//! The host's one error type. Every message is meant for the person at the
//! command line: it names the file or option at fault and what is wrong.

use crate::image::io::ImageError;
use crate::scene::load::SceneError;
use std::fmt;
use std::path::PathBuf;
use tempera_kernel::Error as KernelError;

/// What can go wrong in the host, from a scene file to a benchmark.
#[derive(Debug)]
pub enum Error {
    /// A scene file or built-in name that did not load; its message is
    /// located (file:line:column).
    Scene(SceneError),
    /// An image that could not be read or written.
    Image(ImageError),
    /// Any other file that could not be read or written; `option` is the
    /// command-line option that named it, if one did.
    Io {
        option: Option<&'static str>,
        path: PathBuf,
        error: std::io::Error,
    },
    /// A stored TOML file (a reference's information) that did not parse or
    /// could not be written.
    Toml { path: PathBuf, message: String },
    /// The camera refused a resolution; `context` says whose resolution.
    Resolution { context: String, error: KernelError },
    /// A command-line value that does not parse; the message quotes it and
    /// says what was expected.
    InvalidValue(String),
    /// An output file whose name does not end in `.extension`.
    OutputExtension {
        option: &'static str,
        path: PathBuf,
        extension: &'static str,
    },
    /// An output file in a directory that does not exist.
    OutputDirectory {
        option: &'static str,
        path: PathBuf,
        directory: PathBuf,
    },
    /// An output that exists as a directory, or whose directory cannot be
    /// written to (found by creating and removing a file beside it).
    OutputNotWritable {
        option: &'static str,
        path: PathBuf,
        reason: String,
    },
    /// Two outputs that name the same file.
    SameOutput {
        first: &'static str,
        second: &'static str,
        path: PathBuf,
    },
    /// An option given to a method that does not read it.
    MethodOption {
        option: &'static str,
        methods: &'static str,
    },
    /// An option of the Metropolis methods given with `--method pt`.
    MetropolisOption { option: &'static str },
    /// A path-tracing option given with a Metropolis method; `instead` is
    /// the option those take.
    PathTracingOption {
        option: &'static str,
        instead: &'static str,
    },
    /// A longest path beyond what the Metropolis methods' chains can hold.
    PathTooLong { max_length: u32, capacity: usize },
    /// A crop rectangle (x, y, width, height) that leaves the image at `path`.
    CropOutside {
        crop: [u32; 4],
        path: PathBuf,
        size: (u32, u32),
    },
    /// A reference image no comparison can use (NaN or infinite pixels, or
    /// black everywhere); the message says which.
    UnusableReference(String),
    /// Two images to compare have different sizes.
    ImageSizes {
        reference: (u32, u32),
        test: (u32, u32),
    },
    /// The bootstrap pool could not start the chains.
    Bootstrap(crate::render::metropolis::pool::PoolError),
    /// Anything else the kernel refused.
    Kernel(KernelError),
    /// A reference that cannot serve as one (another scene's, a damaged
    /// film, not converged enough); the message says which and what to do.
    Reference(String),
    /// The plotting library failed.
    Plot(String),
    /// A shard's part file that cannot be read or merged (damaged, cut
    /// short, of another render); the message names the file and why.
    Part(String),
    /// The user stopped a run whose partial result is of no use.
    Interrupted,
    /// `error`, in the course of what `context` says.
    Context { context: String, error: Box<Error> },
}

/// The result of a host operation.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// True for a mistake in the command line itself, found without
    /// reading or writing anything: the program exits with status 2 for
    /// these, as for the argument parser's own, and 1 for failures at run
    /// time.
    pub fn is_usage(&self) -> bool {
        match self {
            Error::InvalidValue(_)
            | Error::OutputExtension { .. }
            | Error::MetropolisOption { .. }
            | Error::PathTracingOption { .. }
            | Error::MethodOption { .. }
            | Error::PathTooLong { .. }
            | Error::SameOutput { .. } => true,
            Error::Resolution { context, .. } => context.starts_with("--resolution"),
            Error::Context { error, .. } => error.is_usage(),
            _ => false,
        }
    }

    /// An I/O error on `path`, as `map_err` wants it.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |error| Error::Io {
            option: None,
            path,
            error,
        }
    }

    /// This error, said to have happened while doing `context`.
    pub fn context(self, context: impl fmt::Display) -> Error {
        Error::Context {
            context: context.to_string(),
            error: Box::new(self),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Scene(e) => e.fmt(f),
            Error::Image(e) => e.fmt(f),
            Error::Io {
                option,
                path,
                error,
            } => {
                if let Some(option) = option {
                    write!(f, "{option} ")?;
                }
                write!(f, "{}: {error}", path.display())
            }
            Error::Toml { path, message } => write!(f, "{}: {message}", path.display()),
            Error::Resolution { context, error } => write!(f, "{context}: {error}"),
            Error::OutputExtension {
                option,
                path,
                extension,
            } => write!(
                f,
                "{option} {}: the file name must end in .{extension}",
                path.display()
            ),
            Error::OutputDirectory {
                option,
                path,
                directory,
            } => write!(
                f,
                "{option} {}: directory {} does not exist",
                path.display(),
                directory.display()
            ),
            Error::OutputNotWritable {
                option,
                path,
                reason,
            } => write!(
                f,
                "{option} {}: cannot be written ({reason}); nothing was rendered",
                path.display()
            ),
            Error::SameOutput {
                first,
                second,
                path,
            } => write!(
                f,
                "{first} and {second} both name {}: each output needs a file of its own",
                path.display()
            ),
            Error::UnusableReference(message) => f.write_str(message),
            Error::MethodOption { option, methods } => {
                write!(f, "{option} is only for {methods}")
            }
            Error::MetropolisOption { option } => write!(
                f,
                "{option} is for the Metropolis methods (--method remlt, mlt or pssmlt), not --method pt"
            ),
            Error::PathTracingOption { option, instead } => write!(
                f,
                "{option} is for --method pt; the Metropolis methods take {instead}"
            ),
            Error::PathTooLong {
                max_length,
                capacity,
            } => write!(
                f,
                "--max-length {max_length} is longer than the path capacity of the Metropolis methods ({capacity} segments)"
            ),
            Error::CropOutside {
                crop: [x, y, w, h],
                path,
                size: (width, height),
            } => write!(
                f,
                "--crop {x},{y},{w},{h} does not fit in {} ({width}x{height})",
                path.display()
            ),
            Error::ImageSizes { reference, test } => write!(
                f,
                "image sizes differ: reference {}x{}, test {}x{}",
                reference.0, reference.1, test.0, test.1
            ),
            Error::Bootstrap(e) => write!(f, "{e}"),
            Error::InvalidValue(message)
            | Error::Reference(message)
            | Error::Plot(message)
            | Error::Part(message) => f.write_str(message),
            Error::Interrupted => f.write_str("interrupted"),
            Error::Kernel(e) => write!(f, "{e}"),
            Error::Context { context, error } => write!(f, "{context}: {error}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Scene(e) => Some(e),
            Error::Image(e) => Some(e),
            Error::Io { error, .. } => Some(error),
            Error::Context { error, .. } => Some(error.as_ref()),
            _ => None,
        }
    }
}

impl From<SceneError> for Error {
    fn from(e: SceneError) -> Error {
        Error::Scene(e)
    }
}

impl From<ImageError> for Error {
    fn from(e: ImageError) -> Error {
        Error::Image(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_option_or_file_and_chain_their_causes() {
        let not_found = || std::io::Error::from(std::io::ErrorKind::NotFound);
        let e = Error::Io {
            option: Some("--stats-json"),
            path: "out/x.json".into(),
            error: not_found(),
        };
        assert!(
            e.to_string().starts_with("--stats-json out/x.json: "),
            "{e}"
        );
        let e = Error::io("a.toml")(not_found()).context("cornell");
        assert!(e.to_string().starts_with("cornell: a.toml: "), "{e}");
        assert!(std::error::Error::source(&e).is_some());
        let e = Error::MetropolisOption { option: "--chains" };
        assert_eq!(
            e.to_string(),
            "--chains is for the Metropolis methods (--method remlt, mlt or pssmlt), not --method pt"
        );
    }
}
