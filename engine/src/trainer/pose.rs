//! Pose files (`data/poses/*.toml`): target segment angles, the joints that must
//! be visible, and spoken corrections per joint in each language.
//!
//! The format grew to take in the paper's own pose library (`tutor poses
//! import`, [`super::import`]) without touching a shipped file: every
//! addition is optional, and a file that has none of them reads and scores
//! exactly as before.
//! - A pose may leave out a joint's target. The paper's library has two poses
//!   with no `neck`: inventing one would score users against an angle nobody
//!   chose, so a joint without a target is simply not scored (and so cannot
//!   be a key joint, carry a correction or a gesture).
//! - `[gestures]` names, per joint, the robot's motion sequences that show
//!   that joint's correction (the paper's `show_correction`); the coach's
//!   correction of the joint plays them after the words. A separate table,
//!   not a field of `[corrections.*]`, because corrections are words in two
//!   languages and gestures are the robot's, the same in both.
//! - `[critical_joints]` keeps the paper's short Italian phrases per joint as
//!   they were. Scoring never reads them: what must be visible is
//!   `key_joints` (an import makes it the critical joints' segments), so the
//!   phrases stay for the people who wrote them, not as a second rule.
//! - `[icub]` may name a motion `sequence` instead of (or beside) joint
//!   targets: the paper's robot showed a pose by playing a sequence of its
//!   own, and a lab that has one should not have to reverse it into joint
//!   angles. With both, the joints are reached first, then the sequence plays.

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
    /// Target segment angles in degrees (image x axis, y up). A joint left
    /// out is not scored.
    pub targets: BTreeMap<String, f64>,
    /// Joints that must be visible to score the pose at all.
    pub key_joints: Vec<String>,
    /// Overrides the session tolerance for this pose.
    pub tolerance_deg: Option<f64>,
    pub corrections: BTreeMap<String, Bilingual>,
    /// The robot's motion sequences that show a joint's correction, played
    /// in order after the correction is said.
    #[serde(default)]
    pub gestures: BTreeMap<String, Vec<String>>,
    /// The paper's `critical_joints` phrases, kept as written (never scored).
    #[serde(default)]
    pub critical_joints: BTreeMap<String, Vec<String>>,
    /// What the robot says when it shows the pose.
    pub instruction: Bilingual,
    /// How iCub shows it (required: the tutor demonstrates every pose).
    pub icub: Option<IcubPose>,
}

/// How the robot shows a pose: ctpService joint targets per part
/// (`left_arm = [...]`) reached in `time_s`, a motion `sequence` the robot's
/// motion player knows, or both (joints first).
#[derive(Debug, Clone, Deserialize)]
pub struct IcubPose {
    /// Seconds to reach the joint targets; required with them.
    pub time_s: Option<f64>,
    pub sequence: Option<String>,
    #[serde(flatten)]
    pub parts: BTreeMap<String, Vec<f64>>,
}

/// Seconds a move takes when a pose built in code names none (a parsed file
/// with joint targets always does).
const DEFAULT_MOVE_S: f64 = 3.0;

impl IcubPose {
    pub fn moves(&self) -> Vec<crate::robot::PartMove> {
        let time_s = self.time_s.unwrap_or(DEFAULT_MOVE_S);
        self.parts
            .iter()
            .map(|(part, positions)| crate::robot::PartMove {
                part: part.clone(),
                time_s,
                positions: positions.clone(),
            })
            .collect()
    }
}

impl PoseSpec {
    /// The joint's target angle, or `None` where the pose does not score it.
    pub fn target(&self, j: Joint) -> Option<f64> {
        self.targets.get(j.name()).copied()
    }

    /// The joints this pose scores, in [`Joint::ALL`] order.
    pub fn scored(&self) -> Vec<Joint> {
        Joint::ALL
            .into_iter()
            .filter(|j| self.targets.contains_key(j.name()))
            .collect()
    }

    pub fn key(&self) -> Vec<Joint> {
        self.key_joints
            .iter()
            .filter_map(|n| Joint::from_name(n))
            .collect()
    }

    /// The gestures that show `j`'s correction (none for most poses).
    pub fn gestures(&self, j: Joint) -> &[String] {
        self.gestures.get(j.name()).map_or(&[], |g| g.as_slice())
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

/// Longest motion sequence name: the names are the lab's own (`aeroplano_armL`,
/// `rest_position`); 64 characters is room for any of them.
pub const MAX_SEQUENCE_NAME: usize = 64;

/// A motion sequence name (`[icub] sequence`, `[gestures]`) the drivers can
/// send as one token: it becomes a word in a YARP Bottle and the argument of
/// a serial `PLAY` line, so spaces, quotes and control characters, which
/// would split or break either, are refused here rather than on the robot.
pub fn check_sequence_name(field: &str, name: &str) -> Result<(), String> {
    let ok = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if name.is_empty() || name.len() > MAX_SEQUENCE_NAME || !name.chars().all(ok) {
        return Err(format!(
            "{field} = {name:?} is not a motion sequence name: 1 to {MAX_SEQUENCE_NAME} \
             ASCII letters, digits, '_', '-' or '.'"
        ));
    }
    Ok(())
}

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
        return Err(
            "[icub] is missing: the joint targets or the motion sequence the robot shows the pose with"
                .into(),
        );
    };
    if let Some(seq) = &icub.sequence {
        check_sequence_name("icub.sequence", seq)?;
    }
    match icub.time_s {
        Some(t) if !(0.5..=10.0).contains(&t) => {
            return Err(format!("icub.time_s = {t} is not within 0.5..10 s"));
        }
        None if !icub.parts.is_empty() => {
            return Err(
                "icub.time_s is missing: the seconds (0.5..10) the joint targets are reached in"
                    .into(),
            );
        }
        _ => {}
    }
    if icub.parts.is_empty() && icub.sequence.is_none() {
        return Err("[icub] names no part and no sequence".into());
    }
    for (part, pos) in &icub.parts {
        crate::robot::icub::check(part, pos).map_err(|e| format!("icub: {e}"))?;
    }
    if p.targets.is_empty() {
        return Err("[targets] is empty: a pose scores at least one joint".into());
    }
    for j in Joint::ALL {
        let n = j.name();
        let targeted = p.targets.contains_key(n);
        if targeted && !p.corrections.contains_key(n) {
            return Err(format!("corrections.{n} is missing"));
        }
        if targeted {
            continue;
        }
        // A joint without a target is not scored: nothing may depend on it.
        let unscored = |what: String| {
            format!(
                "targets.{n} is missing, but {what}: a joint without a target is not scored, \
                 so it can have no correction, gesture or critical phrase and cannot be a key joint"
            )
        };
        if p.corrections.contains_key(n) {
            return Err(unscored(format!("corrections.{n} is given")));
        }
        if p.key_joints.iter().any(|k| k == n) {
            return Err(unscored(format!("key_joints names {n}")));
        }
        if p.gestures.contains_key(n) {
            return Err(unscored(format!("gestures.{n} is given")));
        }
        if p.critical_joints.contains_key(n) {
            return Err(unscored(format!("critical_joints.{n} is given")));
        }
    }
    for k in p
        .targets
        .keys()
        .chain(p.corrections.keys())
        .chain(p.key_joints.iter())
        .chain(p.gestures.keys())
        .chain(p.critical_joints.keys())
    {
        if Joint::from_name(k).is_none() {
            return Err(format!("{k:?} is not a joint; joints: {}", joint_list()));
        }
    }
    for (joint, names) in &p.gestures {
        for (i, g) in names.iter().enumerate() {
            check_sequence_name(&format!("gestures.{joint}[{i}]"), g)?;
        }
    }
    for (joint, phrases) in &p.critical_joints {
        if let Some(i) = phrases.iter().position(|t| t.trim().is_empty()) {
            return Err(format!("critical_joints.{joint}[{i}] is empty"));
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

    /// The additions for imported libraries, each on a shipped file: a joint
    /// left unscored, gestures, critical phrases, a pose shown by a sequence.
    #[test]
    fn unscored_joints_gestures_and_sequences_are_read_and_checked() {
        let text = EMBEDDED.iter().find(|(f, _)| *f == "tree.toml").unwrap().1;
        let no_neck = text.replace("neck = 90\n", "").replace(
            "[corrections.neck]\nen = \"Keep your head upright, in line with your spine.\"\n\
             it = \"Tieni la testa dritta, in linea con la schiena.\"\n",
            "",
        );
        let body = text.split("[icub]").next().unwrap();
        let p = parse(Path::new("t.toml"), &no_neck).unwrap();
        assert_eq!(p.target(Joint::Neck), None);
        assert_eq!(p.scored().len(), 8);
        let ok = |t: &str| parse(Path::new("t.toml"), t).unwrap();
        let refused = |t: &str| parse(Path::new("t.toml"), t).unwrap_err().to_string();
        let p = ok(&format!(
            "{text}\n[gestures]\nleft_knee = [\"albero_legL\", \"rest_position\"]\n"
        ));
        assert_eq!(
            p.gestures(Joint::LeftKnee),
            ["albero_legL", "rest_position"]
        );
        assert!(p.gestures(Joint::Neck).is_empty());
        let p = ok(&format!("{body}[icub]\nsequence = \"albero\"\n"));
        let icub = p.icub.unwrap();
        assert_eq!(icub.sequence.as_deref(), Some("albero"));
        assert!(icub.moves().is_empty());
        let p = ok(&format!("{text}sequence = \"albero\"\n"));
        assert_eq!(p.icub.unwrap().moves().len(), 5);
        let p = ok(&format!(
            "{text}\n[critical_joints]\nleft_knee = [\"ginocchio in fuori\"]\n"
        ));
        assert_eq!(p.critical_joints["left_knee"], ["ginocchio in fuori"]);
        for (t, says) in [
            (
                no_neck.replace("key_joints = [", "key_joints = [\"neck\", "),
                "targets.neck is missing, but key_joints names neck",
            ),
            (
                format!("{no_neck}\n[gestures]\nneck = [\"albero_head\"]\n"),
                "targets.neck is missing, but gestures.neck is given",
            ),
            (
                format!("{no_neck}\n[critical_joints]\nneck = [\"testa\"]\n"),
                "targets.neck is missing, but critical_joints.neck is given",
            ),
            (
                format!("{text}\n[gestures]\nleft_knee = [\"two words\"]\n"),
                "gestures.left_knee[0] = \"two words\" is not a motion sequence name",
            ),
            (
                format!("{text}\n[gestures]\nleft_tail = [\"x\"]\n"),
                "\"left_tail\" is not a joint",
            ),
            (
                format!("{text}\n[critical_joints]\nleft_knee = [\" \"]\n"),
                "critical_joints.left_knee[0] is empty",
            ),
            (
                format!("{body}[icub]\nsequence = \"a;b\"\n"),
                "icub.sequence = \"a;b\" is not a motion sequence name",
            ),
            (
                format!("{body}[icub]\nleft_arm = [-95, 25, 10, 70]\n"),
                "icub.time_s is missing",
            ),
            (
                format!("{body}[icub]\ntime_s = 2.0\n"),
                "[icub] names no part and no sequence",
            ),
            (
                text.split("[targets]").next().unwrap().to_string()
                    + "[targets]\n[corrections]\n[icub]\nsequence = \"x\"\n",
                "[targets] is empty",
            ),
        ] {
            let e = refused(&t);
            assert!(e.contains("t.toml") && e.contains(says), "{says}: {e}");
        }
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
