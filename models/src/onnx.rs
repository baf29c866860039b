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

/// Check that `lib` is a whole 64-bit little-endian ELF file before it is
/// loaded: the loader maps a library without reading it, and a truncated one
/// (a fetch cut short, a full disk) then kills the process with SIGBUS at
/// its first touch of a missing page, with no message. Every loadable
/// segment and the section table must lie inside the file.
pub fn check_library(lib: &Path) -> Result<(), String> {
    use std::io::Read;
    let bad = |m: &str| {
        Err(format!(
            "{}: {m} (run `tutor models fetch` to fetch it again)",
            lib.display()
        ))
    };
    // Decided on the opened file, which is then what is measured.
    let mut f = match tutor_engine::util::open_regular(lib) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => return bad("not a regular file"),
        Err(e) => return Err(format!("{}: {e} (run `tutor models fetch`)", lib.display())),
    };
    let len = f
        .metadata()
        .map_err(|e| format!("{}: {e}", lib.display()))?
        .len();
    let mut head = vec![0u8; 64];
    if f.read_exact(&mut head).is_err() || &head[..4] != b"\x7fELF" {
        return bad("not a shared library (no ELF header)");
    }
    if head[4] != 2 || head[5] != 1 {
        return bad("not a 64-bit little-endian library");
    }
    let u16_at = |b: &[u8], i: usize| u16::from_le_bytes([b[i], b[i + 1]]) as u64;
    let u64_at = |b: &[u8], i: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&b[i..i + 8]);
        u64::from_le_bytes(w)
    };
    let (phoff, shoff) = (u64_at(&head, 0x20), u64_at(&head, 0x28));
    let (phentsize, phnum) = (u16_at(&head, 0x36), u16_at(&head, 0x38));
    let (shentsize, shnum) = (u16_at(&head, 0x3A), u16_at(&head, 0x3C));
    let ends_inside = |off: u64, n: u64, size: u64| {
        n.checked_mul(size)
            .and_then(|b| b.checked_add(off))
            .is_some_and(|end| end <= len)
    };
    if phentsize < 56 {
        return bad(&format!(
            "program headers of {phentsize} bytes; a 64-bit library has 56"
        ));
    }
    if !ends_inside(shoff, shnum, shentsize) || !ends_inside(phoff, phnum, phentsize) {
        return bad(&format!(
            "truncated: {len} bytes, shorter than its own headers say"
        ));
    }
    let mut ph = vec![0u8; (phnum * phentsize) as usize];
    use std::io::Seek;
    f.seek(std::io::SeekFrom::Start(phoff))
        .and_then(|_| f.read_exact(&mut ph))
        .map_err(|e| format!("{}: {e}", lib.display()))?;
    for p in ph.chunks_exact(phentsize as usize) {
        // PT_LOAD: bytes the loader maps from the file.
        let kind = u32::from_le_bytes([p[0], p[1], p[2], p[3]]);
        if kind == 1 && !ends_inside(u64_at(p, 8), 1, u64_at(p, 32)) {
            return bad(&format!(
                "truncated: {len} bytes, a segment lies past the end"
            ));
        }
    }
    Ok(())
}

/// Load ONNX Runtime once for the process. Only one library can be loaded:
/// a second call with another path is refused rather than ignored.
pub fn init_runtime(lib: &Path) -> Result<(), PerceptionError> {
    let want = lib.display().to_string();
    let got = RUNTIME.get_or_init(|| {
        check_library(lib)?;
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

#[cfg(test)]
mod tests {
    use super::check_library;

    #[test]
    fn a_whole_library_passes_and_a_truncated_one_is_named() {
        // This test's own executable is an ELF file with the same layout.
        let exe = std::env::current_exe().unwrap();
        check_library(&exe).unwrap();
        let bytes = std::fs::read(&exe).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let cut = dir.path().join("libonnxruntime.so");
        for keep in [bytes.len() / 2, bytes.len() - 1, 100, 10] {
            std::fs::write(&cut, &bytes[..keep]).unwrap();
            let e = check_library(&cut).unwrap_err();
            assert!(
                e.contains("libonnxruntime.so") && (e.contains("truncated") || e.contains("ELF")),
                "{keep}: {e}"
            );
        }
        std::fs::write(&cut, b"#!/bin/sh\n").unwrap();
        assert!(check_library(&cut).unwrap_err().contains("no ELF header"));
        assert!(check_library(dir.path())
            .unwrap_err()
            .contains("not a regular file"));
    }
}
