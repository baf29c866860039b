//! ONNX Runtime for every ONNX model here (MoveNet, BlazeFace and the face
//! descriptor in `vision`, the Piper voice in `tts`): the library is loaded
//! at run time from the `onnxruntime` wheel's `.so`, once per process, and
//! sessions are built on that one environment.

use ort::environment::Environment;
use ort::session::Session;
use std::path::Path;
use std::sync::OnceLock;
use tutor_engine::perception::PerceptionError;

static RUNTIME: OnceLock<Result<(String, Environment), String>> = OnceLock::new();

/// Load ONNX Runtime once for the process. Only one library can be loaded:
/// a second call with another path is refused rather than ignored.
pub fn init_runtime(lib: &Path) -> Result<(), PerceptionError> {
    let want = lib.display().to_string();
    let got = RUNTIME.get_or_init(|| {
        let env = ort::init_from(lib)
            .map_err(|e| {
                format!("{want}: cannot load ONNX Runtime: {e} (run `tutor models fetch`)")
            })?
            .with_name("tutor")
            .build()
            .map_err(|e| format!("ONNX Runtime: {e}"))?;
        Ok((want.clone(), env))
    });
    match got {
        Ok((p, _)) if *p == want => Ok(()),
        Ok((p, _)) => Err(PerceptionError::Model(format!(
            "ONNX Runtime is already loaded from {p}, not {want}"
        ))),
        Err(e) => Err(PerceptionError::Model(e.clone())),
    }
}

pub(crate) fn load_session(model: &Path, threads: usize) -> Result<Session, PerceptionError> {
    if !model.is_file() {
        return Err(PerceptionError::Model(format!(
            "{}: no such model; run `tutor models fetch`",
            model.display()
        )));
    }
    let env = match RUNTIME.get() {
        Some(Ok((_, env))) => env,
        _ => {
            return Err(PerceptionError::Model(
                "ONNX Runtime is not loaded (init_runtime first)".into(),
            ))
        }
    };
    Session::builder(env)
        .map_err(|e| PerceptionError::Model(e.to_string()))?
        .with_intra_threads(threads)
        .map_err(model_err)?
        // Measured: 62 against 77 ms a MoveNet frame with the default level.
        .with_optimization_level(ort::session::builder::GraphOptimizationLevel::Level3)
        .map_err(model_err)?
        .commit_from_file(model)
        .map_err(|e| PerceptionError::Model(format!("{}: {e}", model.display())))
}

pub(crate) fn model_err(e: impl std::fmt::Display) -> PerceptionError {
    PerceptionError::Model(e.to_string())
}
