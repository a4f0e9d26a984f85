//! `whitted.SceneError`: every way a scene can be refused, with the file, line, column,
//! message and suggestion the command line prints.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use whitted::io::SceneFileError;
use whitted::io::mesh::{Location, MeshFileError};
use whitted::scene::BuildError;

pyo3::create_exception!(
    whitted,
    SceneError,
    PyException,
    "A scene that cannot be read or built.\n\n\
     ``str(error)`` is the text ``whitted render`` prints after ``error:`` (with the offending \
     line underlined where there is one). Attributes: ``file`` (str), ``line`` and ``column`` \
     (1-based ints, or None where the problem has no place in the file), ``message`` (str) and \
     ``suggestion`` (str or None, e.g. \"did you mean `radius`?\")."
);

/// A located problem, before it becomes a `SceneError`.
pub struct Located {
    pub file: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub message: String,
    pub suggestion: Option<String>,
    /// The whole text, as the CLI prints it.
    pub text: String,
}

impl Located {
    pub fn into_err(self, py: Python<'_>) -> PyErr {
        let err = SceneError::new_err(self.text);
        let value = err.value(py);
        let set = || -> PyResult<()> {
            value.setattr("file", self.file)?;
            value.setattr("line", self.line)?;
            value.setattr("column", self.column)?;
            value.setattr("message", self.message)?;
            value.setattr("suggestion", self.suggestion)?;
            Ok(())
        };
        match set() {
            Ok(()) => err,
            Err(e) => e,
        }
    }
}

impl From<&SceneFileError> for Located {
    fn from(e: &SceneFileError) -> Self {
        Located {
            file: e.path.display().to_string(),
            line: e.location.map(|l| l.0),
            column: e.location.map(|l| l.1),
            message: e.message.clone(),
            suggestion: e.help.clone(),
            text: e.to_string().trim_end().to_string(),
        }
    }
}

impl From<&MeshFileError> for Located {
    fn from(e: &MeshFileError) -> Self {
        let (line, message) = match e.location {
            Some(Location::Line(l)) => (Some(l), e.message.clone()),
            Some(Location::Byte(b)) => (None, format!("at byte {b}: {}", e.message)),
            None => (None, e.message.clone()),
        };
        Located {
            file: e.path.display().to_string(),
            line,
            column: None,
            message,
            suggestion: None,
            text: e.to_string(),
        }
    }
}

/// A description that does not build, as the CLI words it: `NAME: problem`.
pub fn build_error(py: Python<'_>, file: &str, e: &BuildError) -> PyErr {
    Located {
        file: file.to_string(),
        line: None,
        column: None,
        message: e.to_string(),
        suggestion: None,
        text: format!("{file}: {e}"),
    }
    .into_err(py)
}

pub fn scene_file_error(py: Python<'_>, e: &SceneFileError) -> PyErr {
    Located::from(e).into_err(py)
}

pub fn mesh_file_error(py: Python<'_>, e: &MeshFileError) -> PyErr {
    Located::from(e).into_err(py)
}
