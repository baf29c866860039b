//! The real MiniLM embedder on the model files `tutor models fetch` obtains
//! (fails, not skips, without them: run ./setup.sh).

use std::path::{Path, PathBuf};
use tutor_engine::memory::embed::Embedder;
use tutor_models::minilm::MiniLm;

fn models_dir() -> PathBuf {
    let home = std::env::var_os("TUTOR_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("XDG_DATA_HOME").map(|x| Path::new(&x).join("tutor")))
        .unwrap_or_else(|| {
            Path::new(&std::env::var_os("HOME").expect("HOME")).join(".local/share/tutor")
        });
    home.join("models")
}

fn cos(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[test]
fn similar_sentences_are_closer_than_unrelated_ones() {
    let mut m = MiniLm::load(&models_dir()).expect("run ./setup.sh to fetch the models");
    assert_eq!(m.dim(), 384);
    let v = m
        .embed(&[
            "Who goes swimming every week?".to_string(),
            "Giulia swims three times a week in the pool.".to_string(),
            "Luca works as an accountant in Milan.".to_string(),
        ])
        .unwrap();
    for x in &v {
        let n: f32 = x.iter().map(|a| a * a).sum::<f32>().sqrt();
        assert!((n - 1.0).abs() < 1e-4, "unit length: {n}");
    }
    let (near, far) = (cos(&v[0], &v[1]), cos(&v[0], &v[2]));
    assert!(near > far + 0.2, "near {near} far {far}");
    // Padding in a batch does not change a sentence's vector.
    let alone = m
        .embed(&["Who goes swimming every week?".to_string()])
        .unwrap();
    assert!(cos(&alone[0], &v[0]) > 0.9999);
}

#[test]
fn missing_files_say_to_fetch() {
    let e = MiniLm::load(Path::new("/nonexistent"))
        .err()
        .expect("missing")
        .to_string();
    assert!(
        e.contains("run `tutor models fetch`") && e.contains("all-minilm-l6-v2"),
        "{e}"
    );
}
