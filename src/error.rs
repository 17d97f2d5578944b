//! The library's one error type: every message names the file, line or key and the cause.

use std::path::{Path, PathBuf};

/// Result alias used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong on user input. Messages are one line and name what is wrong
/// and where (file, line, column, key).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An operating-system I/O error on a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file whose content could not be parsed (line is 1-based when known).
    #[error("{}{}: {msg}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number, when known.
        line: Option<usize>,
        /// What is wrong.
        msg: String,
    },
    /// An image that could not be decoded or cannot be scored.
    #[error("{}: {msg}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// A parameter outside its valid range, or an inconsistent combination.
    #[error("invalid parameter `{key}`: {msg}")]
    Param {
        /// The parameter (CLI flag, TOML key or struct field).
        key: String,
        /// What is wrong.
        msg: String,
    },
    /// A table column that is required but missing, or holds unusable values.
    #[error("{}column `{column}`: {msg}", path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Column {
        /// The table file, when known.
        path: Option<PathBuf>,
        /// The column.
        column: String,
        /// What is wrong.
        msg: String,
    },
    /// A section that went through the pipeline but yields no face (no stalk, no valid column).
    #[error("{0}")]
    Section(String),
    /// A simulation that cannot start or had to stop.
    #[error("simulation: {0}")]
    Sim(String),
    /// A statistical computation that is undefined for the given data.
    #[error("{0}")]
    Stats(String),
    /// A plot that could not be drawn or written.
    #[error("plot {}: {msg}", path.display())]
    Plot {
        /// The output file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// A model fit or evaluation that failed.
    #[error("model: {0}")]
    Model(String),
    /// A computation that needs runs not made yet: they were written down (as a plan) for
    /// another process or machine to make, after which the same command continues.
    #[error("{0}")]
    Pending(String),
    /// An output that would destroy data (an input, an existing file, a link or device node)
    /// or exceed a limit, refused before anything was written.
    #[error("{}: {msg}", path.display())]
    Output {
        /// The output path.
        path: PathBuf,
        /// Why it is refused.
        msg: String,
    },
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
    /// A parse error in `path` at 1-based `line`.
    pub fn parse(path: impl AsRef<Path>, line: Option<usize>, msg: impl Into<String>) -> Self {
        Error::Parse {
            path: path.as_ref().to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    /// An invalid parameter.
    pub fn param(key: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Param {
            key: key.into(),
            msg: msg.into(),
        }
    }
    /// An image error on `path`.
    pub fn image(path: impl AsRef<Path>, msg: impl Into<String>) -> Self {
        Error::Image {
            path: path.as_ref().to_path_buf(),
            msg: msg.into(),
        }
    }
    /// A refused output path (see [`crate::safe_out`]).
    pub fn output(path: impl AsRef<Path>, msg: impl Into<String>) -> Self {
        Error::Output {
            path: path.as_ref().to_path_buf(),
            msg: msg.into(),
        }
    }
    /// A column error.
    pub fn column(path: Option<&Path>, column: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Column {
            path: path.map(Path::to_path_buf),
            column: column.into(),
            msg: msg.into(),
        }
    }
}

/// `s` on one line of at most `max` characters: line breaks become spaces, and a longer text is
/// cut with the count of the characters left out.
pub fn clip_line(s: &str, max: usize) -> String {
    let flat: String = s
        .chars()
        .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
        .collect();
    let n = flat.chars().count();
    if n <= max {
        return flat;
    }
    let head: String = flat.chars().take(max).collect();
    format!("{head}… ({} more characters)", n - max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_lines_are_cut_with_the_count_of_the_rest() {
        // 1000 'x' cut at 10: 990 left out.
        let s = clip_line(&"x".repeat(1000), 10);
        assert_eq!(s, format!("{}… (990 more characters)", "x".repeat(10)));
        assert_eq!(clip_line("a\nb", 10), "a b");
    }
}
