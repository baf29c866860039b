//! The face database: who a face belongs to. One JSON file a person under
//! `$TUTOR_HOME/faces/`, readable by the owner only (a face embedding is
//! biometric data), written atomically.

use super::{FaceObservation, FaceQuality, PerceptionError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Euclidean distance under which two dlib embeddings are the same person.
/// dlib's own figure is 0.6 (99.38% on LFW); see the face tests for ours.
pub const DEFAULT_THRESHOLD: f32 = 0.6;
/// At most this many embeddings are kept a person.
pub const MAX_EMBEDDINGS: usize = 5;
/// Numbers in one face embedding: the descriptor (models/src/vision/descriptor.rs,
/// dlib's recognition net) gives 128. Distances between vectors of other
/// lengths compare only a prefix (an empty one matches every face at 0).
pub const EMBEDDING_LEN: usize = 128;
/// Smallest Euclidean norm an embedding may have. Real descriptors have a
/// norm near 1; a vector of zeros (a failed encoder) sits within the match
/// threshold of many faces, so anything this close to zero is refused.
pub const MIN_EMBEDDING_NORM: f32 = 1e-3;

/// Why `e` cannot be a face embedding, or `None` when it can: the right
/// length ([`EMBEDDING_LEN`]), finite, and not (nearly) all zeros.
pub fn embedding_problem(e: &[f32]) -> Option<String> {
    if e.len() != EMBEDDING_LEN {
        return Some(format!("has {} numbers, not {EMBEDDING_LEN}", e.len()));
    }
    if let Some(i) = e.iter().position(|x| !x.is_finite()) {
        return Some(format!("number {i} is {}, not a finite number", e[i]));
    }
    let norm = e.iter().map(|x| x * x).sum::<f32>().sqrt();
    if norm < MIN_EMBEDDING_NORM {
        return Some(format!(
            "is all zeros or nearly (norm {norm:e} < {MIN_EMBEDDING_NORM:e})"
        ));
    }
    None
}

#[derive(Debug, Clone, Copy)]
pub struct QualityGate {
    pub min_size_px: f64,
    pub min_sharpness: f64,
    pub min_frontal: f64,
}

impl Default for QualityGate {
    fn default() -> Self {
        QualityGate {
            min_size_px: 64.0,
            min_sharpness: 20.0,
            min_frontal: 0.5,
        }
    }
}

impl QualityGate {
    /// `None` when the face passes, else why not.
    pub fn reject(&self, q: &FaceQuality) -> Option<String> {
        if q.size_px < self.min_size_px {
            Some(format!(
                "face too small ({:.0} px < {:.0})",
                q.size_px, self.min_size_px
            ))
        } else if q.sharpness < self.min_sharpness {
            Some(format!(
                "face blurred (sharpness {:.1} < {:.1})",
                q.sharpness, self.min_sharpness
            ))
        } else if q.frontal < self.min_frontal {
            Some(format!(
                "face turned away (frontal {:.2} < {:.2})",
                q.frontal, self.min_frontal
            ))
        } else {
            None
        }
    }

    /// Rank for choosing the best frames: bigger, sharper, more frontal.
    pub fn rank(q: &FaceQuality) -> f64 {
        q.size_px.min(200.0) / 200.0 + q.sharpness.min(500.0) / 500.0 + q.frontal
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct FaceFile {
    name: String,
    model: String,
    embeddings: Vec<Vec<f32>>,
    updated: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Match {
    pub name: String,
    pub distance: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Identity {
    Known(Match),
    /// The nearest face, when there is any, and how far it was.
    Unknown {
        nearest: Option<Match>,
    },
}

pub struct FaceDb {
    dir: PathBuf,
    model: String,
    pub threshold: f32,
    people: Vec<FaceFile>,
}

fn slug(name: &str) -> String {
    let s: String = name
        .trim()
        .to_lowercase()
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '-' })
        .collect();
    // Capped like the memory folders: a 500-character name is a person too.
    crate::util::cap_with_hash(
        s.trim_matches('-'),
        crate::memory::dataset::MAX_USER_DIR_CHARS,
    )
}

pub fn distance(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f32>()
        .sqrt()
}

impl FaceDb {
    /// Open (creating) the database in `dir`. `model` names the embedder:
    /// embeddings of another model are not comparable and are refused.
    pub fn open(dir: &Path, model: &str) -> Result<Self, PerceptionError> {
        let io = |e: std::io::Error| PerceptionError::bad(dir.display(), e);
        std::fs::create_dir_all(dir).map_err(io)?;
        set_mode(dir, 0o700).map_err(io)?;
        let mut people = vec![];
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        entries.sort();
        for p in entries {
            let text =
                std::fs::read_to_string(&p).map_err(|e| PerceptionError::bad(p.display(), e))?;
            let f: FaceFile =
                serde_json::from_str(&text).map_err(|e| PerceptionError::bad(p.display(), e))?;
            if f.model != model {
                return Err(PerceptionError::bad(
                    p.display(),
                    format!(
                        "embeddings of model {:?}, not {model:?}; re-enrol this person",
                        f.model
                    ),
                ));
            }
            // A broken entry would match any face: refuse the database
            // rather than greet a stranger by this name.
            for (i, e) in f.embeddings.iter().enumerate() {
                if let Some(why) = embedding_problem(e) {
                    return Err(PerceptionError::bad(
                        p.display(),
                        format!(
                            "{:?}, embedding {i} of {}: {why}; remove the file and re-enrol this person",
                            f.name,
                            f.embeddings.len()
                        ),
                    ));
                }
            }
            people.push(f);
        }
        Ok(FaceDb {
            dir: dir.into(),
            model: model.into(),
            threshold: DEFAULT_THRESHOLD,
            people,
        })
    }

    pub fn names(&self) -> Vec<String> {
        self.people.iter().map(|p| p.name.clone()).collect()
    }

    /// The person `embedding` belongs to. An embedding that could not be a
    /// face's (see [`embedding_problem`]) is nobody's, with no nearest.
    pub fn identify(&self, embedding: &[f32]) -> Identity {
        if let Some(why) = embedding_problem(embedding) {
            tracing::warn!("a face embedding that {why} is not identified");
            return Identity::Unknown { nearest: None };
        }
        let nearest = self
            .people
            .iter()
            .flat_map(|p| {
                p.embeddings
                    .iter()
                    .map(move |e| (p, distance(e, embedding)))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(p, d)| Match {
                name: p.name.clone(),
                distance: d,
            });
        match nearest {
            Some(m) if m.distance < self.threshold => Identity::Known(m),
            nearest => Identity::Unknown { nearest },
        }
    }

    /// Remember `name` by the best of `candidates` that pass `gate`. Poor
    /// frames are skipped, not fatal: the paper lost a user to one bad image.
    /// Returns how many embeddings were kept, or why none could be.
    pub fn enroll(
        &mut self,
        name: &str,
        candidates: &[FaceObservation],
        gate: &QualityGate,
    ) -> Result<usize, PerceptionError> {
        let mut good: Vec<&FaceObservation> = candidates
            .iter()
            .filter(|c| gate.reject(&c.quality).is_none())
            .collect();
        if good.is_empty() {
            let why: Vec<String> = candidates
                .iter()
                .filter_map(|c| gate.reject(&c.quality))
                .collect();
            return Err(PerceptionError::bad(
                format!("enrolling {name}"),
                if why.is_empty() {
                    "no face was seen".to_string()
                } else {
                    format!("no face passed the quality gate: {}", why.join("; "))
                },
            ));
        }
        if let Some((i, why)) = candidates
            .iter()
            .enumerate()
            .find_map(|(i, c)| embedding_problem(&c.embedding).map(|w| (i, w)))
        {
            return Err(PerceptionError::bad(
                format!("enrolling {name}"),
                format!("the embedding of face {i} {why}; nothing was enrolled"),
            ));
        }
        good.sort_by(|a, b| {
            QualityGate::rank(&b.quality).total_cmp(&QualityGate::rank(&a.quality))
        });
        let key = slug(name);
        if key.is_empty() {
            return Err(PerceptionError::bad(
                "name",
                format!("{name:?} has no letters"),
            ));
        }
        // One enroller at a time per database: two processes enrolling the
        // same person would each write back the embeddings they had read,
        // and the later one would drop the other's. Under the lock this
        // person's file is read again, so what another process wrote stays.
        let _lock = self.lock()?;
        // The disk is the truth: a person forgotten by another process since
        // this one opened the database is not brought back.
        self.people.retain(|p| slug(&p.name) != key);
        if let Some(on_disk) = self.read_person(&key) {
            self.people.push(on_disk);
        }
        let idx = match self.people.iter().position(|p| slug(&p.name) == key) {
            Some(i) => i,
            None => {
                self.people.push(FaceFile {
                    name: name.trim().to_string(),
                    model: self.model.clone(),
                    embeddings: vec![],
                    updated: String::new(),
                });
                self.people.len() - 1
            }
        };
        let person = &mut self.people[idx];
        // Newest first, so a face that changes over the years keeps up.
        let mut emb: Vec<Vec<f32>> = good.iter().map(|c| c.embedding.clone()).collect();
        emb.append(&mut person.embeddings);
        emb.truncate(MAX_EMBEDDINGS);
        person.embeddings = emb;
        person.updated = crate::util::now_rfc3339();
        let kept = person.embeddings.len();
        let file = person.clone();
        self.write(&key, &file)?;
        Ok(kept)
    }

    /// Forget a person's face. True when there was one.
    pub fn forget(&mut self, name: &str) -> Result<bool, PerceptionError> {
        let key = slug(name);
        self.people.retain(|p| slug(&p.name) != key);
        let _lock = self.lock()?;
        Self::remove(&self.dir, name)
    }

    /// Delete a person's face file without loading the database (whatever
    /// model made it). True when there was one.
    pub fn remove(dir: &Path, name: &str) -> Result<bool, PerceptionError> {
        let key = slug(name);
        // `.json` is no one's file.
        if key.is_empty() {
            return Err(PerceptionError::bad(
                "name",
                format!("{name:?} has no letters; no face removed"),
            ));
        }
        let path = dir.join(format!("{key}.json"));
        if !path.exists() {
            return Ok(false);
        }
        std::fs::remove_file(&path).map_err(|e| PerceptionError::bad(path.display(), e))?;
        Ok(true)
    }

    /// The database's advisory lock (`.lock` in its folder), held until the
    /// returned file is dropped; the kernel drops it if the holder dies.
    fn lock(&self) -> Result<std::fs::File, PerceptionError> {
        let path = self.dir.join(".lock");
        let err = |e: std::io::Error| PerceptionError::bad(path.display(), e);
        let f = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(err)?;
        f.lock().map_err(err)?;
        Ok(f)
    }

    /// `key`'s entry as it is on disk now, if it is there and valid for
    /// this model.
    fn read_person(&self, key: &str) -> Option<FaceFile> {
        let text = std::fs::read_to_string(self.dir.join(format!("{key}.json"))).ok()?;
        let f: FaceFile = serde_json::from_str(&text).ok()?;
        (f.model == self.model && f.embeddings.iter().all(|e| embedding_problem(e).is_none()))
            .then_some(f)
    }

    fn write(&self, key: &str, f: &FaceFile) -> Result<(), PerceptionError> {
        use std::io::Write;
        let path = self.dir.join(format!("{key}.json"));
        let tmp = self.dir.join(format!(".{key}.json.tmp"));
        let err = |e: std::io::Error| PerceptionError::bad(path.display(), e);
        let mut opts = std::fs::OpenOptions::new();
        opts.write(true).create(true).truncate(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            opts.mode(0o600);
        }
        let written = (|| {
            let mut out = opts.open(&tmp)?;
            out.write_all(
                serde_json::to_string_pretty(f)
                    .expect("serialises")
                    .as_bytes(),
            )?;
            out.sync_all()?;
            set_mode(&tmp, 0o600)?;
            std::fs::rename(&tmp, &path)
        })();
        // A full disk leaves no temporary file behind.
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        written.map_err(err)
    }
}

fn set_mode(p: &Path, mode: u32) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(p, std::fs::Permissions::from_mode(mode))?;
    }
    let _ = (p, mode);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::BBox;

    fn obs(e: &[f32], size: f64) -> FaceObservation {
        let mut v = vec![0.0; 128];
        v[..e.len()].copy_from_slice(e);
        FaceObservation {
            bbox: BBox {
                x0: 0.0,
                y0: 0.0,
                x1: size,
                y1: size,
            },
            score: 0.9,
            embedding: v,
            quality: FaceQuality {
                size_px: size,
                sharpness: 100.0,
                frontal: 0.9,
            },
        }
    }

    #[test]
    fn enroll_identify_forget_with_owner_only_files() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("faces");
        let mut db = FaceDb::open(&dir, "m").unwrap();
        // A small face is skipped, the good one kept.
        let n = db
            .enroll(
                "Anna Rossi",
                &[obs(&[1.0], 20.0), obs(&[1.0, 0.1], 120.0)],
                &QualityGate::default(),
            )
            .unwrap();
        assert_eq!(n, 1);
        let db = FaceDb::open(&dir, "m").unwrap();
        match db.identify(&obs(&[1.0, 0.2], 100.0).embedding) {
            Identity::Known(m) => assert_eq!(m.name, "Anna Rossi"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            db.identify(&obs(&[0.0, 0.0, 1.0], 100.0).embedding),
            Identity::Unknown { nearest: Some(_) }
        ));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let f = std::fs::metadata(dir.join("anna-rossi.json")).unwrap();
            assert_eq!(f.permissions().mode() & 0o777, 0o600);
            let m = std::fs::metadata(&dir).unwrap();
            assert_eq!(m.permissions().mode() & 0o777, 0o700);
        }
        let mut db = FaceDb::open(&dir, "m").unwrap();
        assert!(db.forget("anna rossi").unwrap());
        assert!(!dir.join("anna-rossi.json").exists());
        assert!(FaceDb::open(&dir, "other").is_ok());
    }

    #[test]
    fn two_enrollers_of_one_person_keep_both_faces() {
        let d = tempfile::tempdir().unwrap();
        // Two processes' views of one database, both opened before either
        // enrolled.
        let mut a = FaceDb::open(d.path(), "m").unwrap();
        let mut b = FaceDb::open(d.path(), "m").unwrap();
        a.enroll("Anna", &[obs(&[1.0, 0.0], 120.0)], &QualityGate::default())
            .unwrap();
        let n = b
            .enroll("Anna", &[obs(&[0.0, 1.0], 120.0)], &QualityGate::default())
            .unwrap();
        assert_eq!(n, 2, "b's enroll kept a's face");
        let db = FaceDb::open(d.path(), "m").unwrap();
        assert_eq!(db.people[0].embeddings.len(), 2);
        let left: Vec<_> = std::fs::read_dir(d.path())
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(left.is_empty());
    }

    #[test]
    fn enroll_says_why_every_frame_failed() {
        let d = tempfile::tempdir().unwrap();
        let mut db = FaceDb::open(d.path(), "m").unwrap();
        let e = db
            .enroll("Bo", &[obs(&[1.0], 10.0)], &QualityGate::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("too small"), "{e}");
        let e = db
            .enroll("Bo", &[], &QualityGate::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no face was seen"), "{e}");
    }

    #[test]
    fn embeddings_that_would_match_any_face_are_refused() {
        let mut nan = obs(&[1.0], 100.0);
        nan.embedding[3] = f32::NAN;
        let mut inf = obs(&[1.0], 100.0);
        inf.embedding[0] = f32::INFINITY;
        let mut short = obs(&[1.0], 100.0);
        short.embedding.truncate(0);
        let mut long = obs(&[1.0], 100.0);
        long.embedding.push(0.5);
        let zeros = obs(&[], 100.0);
        for (bad, says) in [
            (short, "has 0 numbers, not 128"),
            (long, "has 129 numbers"),
            (nan, "number 3 is NaN"),
            (inf, "number 0 is inf"),
            (zeros, "all zeros"),
        ] {
            // Enrolling refuses it, and writes nothing.
            let d = tempfile::tempdir().unwrap();
            let mut db = FaceDb::open(d.path(), "m").unwrap();
            db.enroll("Ann", &[obs(&[1.0], 100.0)], &QualityGate::default())
                .unwrap();
            let e = db
                .enroll(
                    "Bo",
                    &[obs(&[1.0], 100.0), bad.clone()],
                    &QualityGate::default(),
                )
                .unwrap_err()
                .to_string();
            assert!(e.contains("enrolling Bo") && e.contains(says), "{e}");
            assert_eq!(db.names(), ["Ann"]);
            assert!(!d.path().join("bo.json").exists());
            // A query like it is nobody (an empty one was Ann at distance 0).
            assert_eq!(
                db.identify(&bad.embedding),
                Identity::Unknown { nearest: None }
            );
            // A file holding it is refused at load, naming file and entry.
            let f = FaceFile {
                name: "Bo".into(),
                model: "m".into(),
                embeddings: vec![obs(&[1.0], 100.0).embedding, bad.embedding.clone()],
                updated: String::new(),
            };
            db.write("bo", &f).unwrap();
            let e = FaceDb::open(d.path(), "m").err().unwrap().to_string();
            assert!(e.contains("bo.json"), "{e}");
            // JSON has no NaN or infinity (they are written as null, which
            // does not parse as a number): only the others reach the check.
            if bad.embedding.iter().all(|x| x.is_finite()) {
                assert!(
                    e.contains("\"Bo\", embedding 1 of 2") && e.contains(says),
                    "{e}"
                );
            }
        }
        // An empty embedding in a file written by hand (JSON `[]`).
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join(".json"), "{}").unwrap();
        assert!(FaceDb::remove(d.path(), "").is_err());
        assert!(FaceDb::remove(d.path(), "--").is_err());
        assert!(d.path().join(".json").exists());
        std::fs::remove_file(d.path().join(".json")).unwrap();
        std::fs::write(
            d.path().join("eve.json"),
            r#"{"name":"Eve","model":"m","embeddings":[[]],"updated":""}"#,
        )
        .unwrap();
        let e = FaceDb::open(d.path(), "m").err().unwrap().to_string();
        assert!(e.contains("eve.json") && e.contains("has 0 numbers"), "{e}");
    }

    #[test]
    fn other_models_embeddings_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let mut db = FaceDb::open(d.path(), "a").unwrap();
        db.enroll("Bo", &[obs(&[1.0], 100.0)], &QualityGate::default())
            .unwrap();
        let e = FaceDb::open(d.path(), "b").err().unwrap().to_string();
        assert!(e.contains("re-enrol"), "{e}");
    }
}
