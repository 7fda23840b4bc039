//! Errors of the evaluation library: each names the file, line and field, or the frame and id.
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("{}:{line}: field `{field}`: {message}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("frame {frame}: {side} id {id} occurs twice")]
    DuplicateId {
        side: &'static str,
        frame: i64,
        id: i64,
    },
}
