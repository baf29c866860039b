//! Pose files (`data/poses/*.toml`): target segment angles, the joints that must
//! be visible, and spoken corrections per joint in each language.

use super::angles::Joint;
use crate::lang::Lang;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bilingual {
    pub en: String,
    pub it: String,
}

impl Bilingual {
    pub fn get(&self, lang: Lang) -> &str {
        match lang {
            Lang::En => &self.en,
            Lang::It => &self.it,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Canonical name, used in tool calls and files.
    pub name: String,
    pub level: u8,
    /// Order inside the level.
    pub order: u8,
    pub display: Bilingual,
    #[serde(default)]
    pub aliases: Vec<String>,
    /// Target segment angles in degrees (image x axis, y up).
    pub targets: BTreeMap<String, f64>,
    /// Joints that must be visible to score the pose at all.
    pub key_joints: Vec<String>,
    /// Overrides the session tolerance for this pose.
    pub tolerance_deg: Option<f64>,
    pub corrections: BTreeMap<String, Bilingual>,
    /// What the robot says when it shows the pose.
    pub instruction: Bilingual,
    /// How iCub shows it (required: the tutor demonstrates every pose).
    pub icub: Option<IcubPose>,
}

/// ctpService joint targets per part (`left_arm = [...]`), reached in `time_s`.
#[derive(Debug, Clone, Deserialize)]
pub struct IcubPose {
    pub time_s: f64,
    #[serde(flatten)]
    pub parts: BTreeMap<String, Vec<f64>>,
}

impl IcubPose {
    pub fn moves(&self) -> Vec<crate::robot::PartMove> {
        self.parts
            .iter()
            .map(|(part, positions)| crate::robot::PartMove {
                part: part.clone(),
                time_s: self.time_s,
                positions: positions.clone(),
            })
            .collect()
    }
}

impl PoseSpec {
    pub fn target(&self, j: Joint) -> f64 {
        self.targets[j.name()]
    }

    pub fn key(&self) -> Vec<Joint> {
        self.key_joints
            .iter()
            .filter_map(|n| Joint::from_name(n))
            .collect()
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    #[error("cannot read pose directory {path}: {source}")]
    Dir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot read pose file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("pose file {path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("unknown pose {name:?}; poses: {known}")]
    Unknown { name: String, known: String },
}

#[derive(Debug, Clone)]
pub struct PoseLibrary {
    poses: Vec<PoseSpec>,
}

/// The shipped pose files, compiled in so the binary works from any directory.
pub const EMBEDDED: &[(&str, &str)] = &[
    ("chair.toml", include_str!("../../../data/poses/chair.toml")),
    (
        "dancer.toml",
        include_str!("../../../data/poses/dancer.toml"),
    ),
    (
        "goddess.toml",
        include_str!("../../../data/poses/goddess.toml"),
    ),
    (
        "half_moon.toml",
        include_str!("../../../data/poses/half_moon.toml"),
    ),
    (
        "mountain.toml",
        include_str!("../../../data/poses/mountain.toml"),
    ),
    (
        "side_angle.toml",
        include_str!("../../../data/poses/side_angle.toml"),
    ),
    ("tree.toml", include_str!("../../../data/poses/tree.toml")),
    (
        "triangle.toml",
        include_str!("../../../data/poses/triangle.toml"),
    ),
    (
        "warrior.toml",
        include_str!("../../../data/poses/warrior.toml"),
    ),
];

impl PoseLibrary {
    pub fn embedded() -> Self {
        let mut poses: Vec<PoseSpec> = EMBEDDED
            .iter()
            .map(|(name, text)| {
                parse(Path::new(name), text).unwrap_or_else(|e| panic!("embedded {e}"))
            })
            .collect();
        poses.sort_by_key(|p| (p.level, p.order));
        Self { poses }
    }

    pub fn load(dir: &Path) -> Result<Self, PoseError> {
        let rd = std::fs::read_dir(dir).map_err(|source| PoseError::Dir {
            path: dir.into(),
            source,
        })?;
        let mut paths: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        paths.sort();
        let mut poses = Vec::new();
        for path in paths {
            let text = std::fs::read_to_string(&path).map_err(|source| PoseError::Read {
                path: path.clone(),
                source,
            })?;
            poses.push(parse(&path, &text)?);
        }
        if poses.is_empty() {
            return Err(PoseError::Invalid {
                path: dir.into(),
                message: "no *.toml pose files".into(),
            });
        }
        poses.sort_by_key(|p| (p.level, p.order));
        Ok(Self { poses })
    }

    pub fn all(&self) -> &[PoseSpec] {
        &self.poses
    }

    pub fn level(&self, level: u8) -> Vec<&PoseSpec> {
        self.poses.iter().filter(|p| p.level == level).collect()
    }

    /// A pose by its name or any alias, case-insensitively.
    pub fn get(&self, name: &str) -> Result<&PoseSpec, PoseError> {
        let n = name.trim().to_lowercase();
        self.poses
            .iter()
            .find(|p| p.name == n || p.aliases.iter().any(|a| a.to_lowercase() == n))
            .ok_or_else(|| PoseError::Unknown {
                name: name.into(),
                known: self
                    .poses
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

/// One pose file's text, read and checked as `PoseLibrary::load` and
/// `embedded` read every file: the one way in, so what a fuzzer or a test
/// feeds here is what the library would accept or refuse.
pub fn parse(path: &Path, text: &str) -> Result<PoseSpec, PoseError> {
    let invalid = |message: String| PoseError::Invalid {
        path: path.into(),
        message,
    };
    let pose: PoseSpec = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
    validate(&pose).map_err(invalid)?;
    Ok(pose)
}

/// Where a target angle may lie, in degrees: segment angles are measured
/// against the image x axis by `atan2` (angles.rs), so they fall in
/// (-180, 180]; -180 is the same direction as 180 and is accepted too.
pub const TARGET_RANGE_DEG: std::ops::RangeInclusive<f64> = -180.0..=180.0;

fn validate(p: &PoseSpec) -> Result<(), String> {
    if !(1..=3).contains(&p.level) {
        return Err(format!("level {} is not 1, 2 or 3", p.level));
    }
    for (joint, v) in &p.targets {
        if !TARGET_RANGE_DEG.contains(v) {
            return Err(format!(
                "pose {:?}: targets.{joint} = {v} is not an angle in degrees within {}..={}",
                p.name,
                TARGET_RANGE_DEG.start(),
                TARGET_RANGE_DEG.end()
            ));
        }
    }
    if let Some(t) = p.tolerance_deg {
        super::coach::check_tolerance("tolerance_deg", t)
            .map_err(|e| format!("pose {:?}: {e}", p.name))?;
    }
    let Some(icub) = &p.icub else {
        return Err("[icub] is missing: the joint targets the robot shows the pose with".into());
    };
    if !(0.5..=10.0).contains(&icub.time_s) {
        return Err(format!(
            "icub.time_s = {} is not within 0.5..10 s",
            icub.time_s
        ));
    }
    if icub.parts.is_empty() {
        return Err("[icub] names no part".into());
    }
    for (part, pos) in &icub.parts {
        crate::robot::icub::check(part, pos).map_err(|e| format!("icub: {e}"))?;
    }
    for j in Joint::ALL {
        if !p.targets.contains_key(j.name()) {
            return Err(format!("targets.{} is missing", j.name()));
        }
        if !p.corrections.contains_key(j.name()) {
            return Err(format!("corrections.{} is missing", j.name()));
        }
    }
    for k in p
        .targets
        .keys()
        .chain(p.corrections.keys())
        .chain(p.key_joints.iter())
    {
        if Joint::from_name(k).is_none() {
            return Err(format!("{k:?} is not a joint; joints: {}", joint_list()));
        }
    }
    Ok(())
}

fn joint_list() -> String {
    Joint::ALL
        .iter()
        .map(|j| j.name())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_levels_of_three_poses() {
        let lib = PoseLibrary::embedded();
        for l in 1..=3 {
            assert_eq!(lib.level(l).len(), 3, "level {l}");
        }
        assert_eq!(lib.get("Albero").unwrap().name, "tree");
        let e = lib.get("crow").unwrap_err().to_string();
        assert!(
            e.starts_with("unknown pose \"crow\"; poses: mountain, tree, chair"),
            "{e}"
        );
    }

    #[test]
    fn shipped_directory_matches_the_embedded_set() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/poses");
        let lib = PoseLibrary::load(&dir).unwrap();
        assert_eq!(lib.all().len(), EMBEDDED.len());
    }

    #[test]
    fn non_finite_or_out_of_range_targets_and_tolerances_are_refused() {
        let (file, text) = EMBEDDED[0];
        assert!(
            text.contains("neck = 90\n"),
            "{file} has the line this test edits"
        );
        let name = toml::from_str::<PoseSpec>(text).unwrap().name;
        for (line, says) in [
            ("neck = nan\n", "targets.neck = NaN"),
            ("neck = inf\n", "targets.neck = inf"),
            ("neck = -inf\n", "targets.neck = -inf"),
            ("neck = 181\n", "targets.neck = 181"),
            ("neck = -180.5\n", "targets.neck = -180.5"),
            ("neck = 90\ntolerance_deg = nan\n", "tolerance_deg = NaN"),
            ("neck = 90\ntolerance_deg = 1000\n", "tolerance_deg = 1000"),
            ("neck = 90\ntolerance_deg = 0\n", "tolerance_deg = 0"),
        ] {
            let dir = tempfile::TempDir::new().unwrap();
            // `tolerance_deg` belongs before the first table.
            let edited = if line.contains("tolerance_deg") {
                format!("{}\n{text}", &line["neck = 90\n".len()..])
            } else {
                text.replace("neck = 90\n", line)
            };
            std::fs::write(dir.path().join("bad.toml"), edited).unwrap();
            let e = PoseLibrary::load(dir.path()).unwrap_err().to_string();
            assert!(
                e.contains("bad.toml") && e.contains(&format!("{name:?}")) && e.contains(says),
                "{line:?}: {e}"
            );
        }
        let dir = tempfile::TempDir::new().unwrap();
        let ok = text.replace("neck = 90\n", "neck = -180\n");
        std::fs::write(
            dir.path().join("ok.toml"),
            format!("tolerance_deg = 90\n{ok}"),
        )
        .unwrap();
        PoseLibrary::load(dir.path()).unwrap();
    }

    #[test]
    fn a_bad_pose_file_names_the_file_and_field() {
        let dir = tempfile::TempDir::new().unwrap();
        let text = EMBEDDED[0].1.replace("neck = 90\n", "");
        std::fs::write(dir.path().join("bad.toml"), text).unwrap();
        let e = PoseLibrary::load(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains("targets.neck is missing"),
            "{e}"
        );
    }
}
