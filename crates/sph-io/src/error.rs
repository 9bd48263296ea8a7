//! The errors of case files, writers and checkpoints.

use std::path::PathBuf;

/// Where a bad key or value sits in a case file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The case file (or `--set` for a command-line override).
    pub origin: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// 1-based column, when known.
    pub column: Option<usize>,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.line, self.column) {
            (Some(l), Some(c)) => write!(f, "{}:{l}:{c}", self.origin),
            (Some(l), None) => write!(f, "{}:{l}", self.origin),
            _ => write!(f, "{}", self.origin),
        }
    }
}

/// A key whose value is outside what it accepts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InvalidValue {
    /// Where.
    pub at: Location,
    /// The dotted key, e.g. `fluid.block[0].upper`.
    pub key: String,
    /// The value found, as written.
    pub value: String,
    /// What it must be.
    pub expected: String,
}

impl std::fmt::Display for InvalidValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: `{}` = {}: {}",
            self.at, self.key, self.value, self.expected
        )
    }
}

/// Everything that can go wrong reading a case, writing output or restarting.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The case file is not valid TOML, or a key is unknown or of the wrong type.
    #[error("{at}: {message}")]
    Syntax {
        /// Where.
        at: Location,
        /// What the parser said (it names the key).
        message: String,
    },
    /// A key has a value outside what it accepts.
    #[error("{0}")]
    Invalid(Box<InvalidValue>),
    /// A `--set key=value` override that cannot be applied.
    #[error("--set {assignment}: {reason}")]
    Override {
        /// The assignment as given.
        assignment: String,
        /// Why it was refused.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// A reference table (CSV) that cannot be read, or a lookup it cannot answer.
    #[error("{origin}: {reason}")]
    Table {
        /// The table (path, and line where it applies).
        origin: String,
        /// What is wrong.
        reason: String,
    },
    /// A study file whose matrix or metric cannot be run.
    #[error("{origin}: {reason}")]
    Study {
        /// The study file.
        origin: String,
        /// What is wrong.
        reason: String,
    },
    /// A mesh file that cannot be read as a triangle mesh.
    #[error("{}:{line}: {reason}", path.display())]
    Mesh {
        /// The mesh file.
        path: PathBuf,
        /// 1-based line (0 when the problem is the file as a whole).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A particle file that cannot be read as one ([`crate::read_particle_csv`]).
    #[error("{}:{line}: {reason}", path.display())]
    ParticleFile {
        /// The particle file.
        path: PathBuf,
        /// 1-based line (0 when the problem is the file as a whole).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A checkpoint that is not one, or is damaged.
    #[error("{}: not a usable checkpoint: {reason}", path.display())]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A checkpoint written by another version of the format.
    #[error(
        "{}: checkpoint format version {found}, this build reads version {expected} only",
        path.display()
    )]
    CheckpointVersion {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads and writes.
        expected: u32,
    },
    /// A point field whose length is not the number of points.
    #[error("point field `{field}` has {found} values for {expected} points")]
    FieldLength {
        /// The field's name.
        field: String,
        /// The number of points.
        expected: usize,
        /// The number of values.
        found: usize,
    },
    /// Two point fields of one name.
    #[error("two point fields are named `{field}`")]
    DuplicateField {
        /// The name.
        field: String,
    },
    /// An error of the particle containers or geometry below.
    #[error(transparent)]
    Core(#[from] sph_core::Error),
}

impl Error {
    /// An invalid-value error.
    pub fn invalid(at: Location, key: String, value: String, expected: String) -> Self {
        Error::Invalid(Box::new(InvalidValue {
            at,
            key,
            value,
            expected,
        }))
    }

    /// A file error with its path.
    pub fn file(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::File {
            path: path.into(),
            source,
        }
    }
}
