//! The paper's own pose library read into tutor's pose format (`tutor poses
//! import DIR`): `DIR/level_N/<name>_pose.JSON`, each with target segment
//! angles (`value`), corrections in Italian and English (`ins`), critical
//! joints with short Italian phrases (`critical_joints`) and the robot's
//! correction gestures (`show_correction`); see
//! `../shared/reference/paper-data-formats.md`.
//!
//! Every pose is made as pose-file text and then read back by
//! [`pose::parse`], the one way into a library, so an imported pose is
//! checked exactly as a hand-written one is, and what is written is what a
//! session will read.
//!
//! Choices (the paper's files say nothing of most of this):
//! - The level is the folder's (`level_1`..`level_3`); inside a level the
//!   poses are ordered by name. The paper never ordered them and names are
//!   the one stable thing a file has (its angles change when a lab tunes it).
//! - The Italian name from the file name is the pose's name (sessions, the
//!   memory dataset and the paper's summaries all use it); the English name
//!   is an alias, from the paper's nine pairs or given by the caller. A pose
//!   with neither gets no alias and a warning, never an invented name.
//! - The files have no display names or instructions, so both are made from
//!   the names ("airplane pose", "Copy my airplane pose and hold it
//!   still."); the Italian needs its article, from the table, else it is
//!   "posizione <name>". Plain on purpose: the robot demonstrates the pose,
//!   and a lab can write better words into the file afterwards.
//! - A segment's first correction sentence is the one spoken; further ones
//!   are kept as comments in the file, so nothing the lab wrote is lost and
//!   the tutor never says two corrections at once.
//! - A scored segment with a correction in one language only is refused:
//!   falling back to the other language would have an Italian session speak
//!   English without anyone noticing.
//! - Key joints (the ones that must be visible) are the critical joints'
//!   segments; their phrases are kept as written.
//! - Angles are converted. The paper computes a segment's angle as
//!   `atan2(y1 - y2, x1 - x2)` on image pixels (y down), tutor as the
//!   direction from the first point to the second with y up
//!   (`angles.rs`): the same y, the opposite x, so theirs is `180 - ours`
//!   (a left shoulder at 180 there is at 0 here). Kept as they were, every
//!   target with a sideways part would be mirrored and the poses could not
//!   be held. Each target's original value stays beside it as a comment;
//!   [`Angles::Tutor`] takes files already in tutor's convention.
//! - The robot shows the whole pose by playing a motion sequence named after
//!   the pose (`[icub] sequence = "<name>"`): the paper's files hold no
//!   joint targets for the whole body, only per-segment gestures
//!   (`<pose>_armL`), which points at a player of per-pose sequences.

use super::angles::Joint;
use super::pose::{self, PoseSpec, TARGET_RANGE_DEG};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The paper's nine poses: Italian name, English name, Italian display name
/// (with the article Italian needs, which cannot be guessed from the name).
pub const PAPER_NAMES: &[(&str, &str, &str)] = &[
    ("aeroplano", "airplane", "posizione dell'aeroplano"),
    ("granchio", "crab", "posizione del granchio"),
    ("guerriero", "warrior", "posizione del guerriero"),
    ("albero", "tree", "posizione dell'albero"),
    ("fenicottero", "flamingo", "posizione del fenicottero"),
    ("lottatore", "wrestler", "posizione del lottatore"),
    ("cactus", "cactus", "posizione del cactus"),
    ("ruota", "wheel", "posizione della ruota"),
    ("triangolo", "triangle", "posizione del triangolo"),
];

/// The library's top-level fields; others are reported and left out.
const FIELDS: [&str; 4] = ["value", "ins", "critical_joints", "show_correction"];

#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The folders and file names: a level folder, a pose's name.
    #[error("{path}: {message}")]
    Layout { path: PathBuf, message: String },
    #[error("{path}: not JSON: {message}")]
    Json { path: PathBuf, message: String },
    /// One field of one file, by its JSON path (`value.left_knee`).
    #[error("{path}: {field}: {message}")]
    Field {
        path: PathBuf,
        field: String,
        message: String,
    },
}

#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// English names by Italian pose name, beside the paper's table (and
    /// over it, for a lab that calls a pose differently).
    pub english: BTreeMap<String, String>,
    pub angles: Angles,
}

/// Which convention the files' angles are in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Angles {
    /// The paper's: `atan2(y1 - y2, x1 - x2)` on image pixels.
    #[default]
    Paper,
    /// Already tutor's (`angles.rs`): taken as they are.
    Tutor,
}

impl Angles {
    /// A file's angle (checked to be in -180..=180) as tutor's, in
    /// (-180, 180]: `180 - theirs` for the paper's.
    pub fn to_tutor(self, deg: f64) -> f64 {
        let v = match self {
            Angles::Tutor => deg,
            Angles::Paper if 180.0 - deg > 180.0 => 180.0 - deg - 360.0,
            Angles::Paper => 180.0 - deg,
        };
        // -0 is the angle 0; written as TOML it would read back as +0.
        v + 0.0
    }
}

/// One pose made from one file.
#[derive(Debug, Clone)]
pub struct ImportedPose {
    /// The JSON file, relative to the library (`level_1/aeroplano_pose.JSON`).
    pub source: PathBuf,
    /// The pose file to write (`aeroplano.toml`).
    pub file_name: String,
    /// Its text, as written.
    pub toml: String,
    /// The text read back, as a session will read it.
    pub spec: PoseSpec,
}

#[derive(Debug, Clone, Default)]
pub struct Import {
    /// By level, then order.
    pub poses: Vec<ImportedPose>,
    /// What was left out or guessed, one line each, naming the file.
    pub warnings: Vec<String>,
}

/// Reads the whole library under `dir`. Nothing is written: the caller
/// writes `poses` once every file has been read and checked, so a bad file
/// leaves nothing half-imported.
pub fn import_dir(dir: &Path, opts: &ImportOptions) -> Result<Import, ImportError> {
    let mut warnings = Vec::new();
    let mut levels: Vec<(u8, PathBuf)> = Vec::new();
    for (name, path, is_dir) in entries(dir)? {
        if !is_dir {
            warnings.push(format!("{}: not a level folder, left out", path.display()));
            continue;
        }
        let level = level_of(&name).map_err(|message| ImportError::Layout {
            path: path.clone(),
            message,
        })?;
        if let Some((_, other)) = levels.iter().find(|(l, _)| *l == level) {
            return Err(ImportError::Layout {
                path,
                message: format!(
                    "a second folder for level {level} (beside {})",
                    other.display()
                ),
            });
        }
        levels.push((level, path));
    }
    if levels.is_empty() {
        return Err(ImportError::Layout {
            path: dir.into(),
            message: "no level_1, level_2 or level_3 folder: the paper's library is \
                      level_N/<name>_pose.JSON"
                .into(),
        });
    }
    levels.sort();
    let mut poses: Vec<ImportedPose> = Vec::new();
    let mut several = 0;
    for (level, folder) in &levels {
        let mut files: Vec<(String, PathBuf)> = Vec::new();
        for (file, path, is_dir) in entries(folder)? {
            match pose_name(&file) {
                Ok(Some(name)) if !is_dir => files.push((name, path)),
                Ok(_) => warnings.push(format!(
                    "{}: not a <name>_pose.JSON file, left out",
                    path.display()
                )),
                Err(message) => return Err(ImportError::Layout { path, message }),
            }
        }
        if files.is_empty() {
            warnings.push(format!("{}: no poses in this level", folder.display()));
        }
        files.sort();
        for (i, (name, path)) in files.iter().enumerate() {
            let order = u8::try_from(i + 1).map_err(|_| ImportError::Layout {
                path: folder.clone(),
                message: "more than 255 poses in one level".into(),
            })?;
            if let Some(p) = poses.iter().find(|p| p.spec.name == *name) {
                return Err(ImportError::Layout {
                    path: path.clone(),
                    message: format!("pose {name:?} is also {}", p.source.display()),
                });
            }
            let text = crate::util::read_regular(path).map_err(|source| ImportError::Read {
                path: path.clone(),
                source,
            })?;
            let rel = path.strip_prefix(dir).unwrap_or(path);
            let english = opts
                .english
                .get(name)
                .map(String::as_str)
                .or_else(|| paper_english(name));
            if english.is_none() {
                warnings.push(format!(
                    "{}: {name:?} is not one of the paper's poses and no English name was given, \
                     so it has no English alias (give one with --alias {name}=ENGLISH)",
                    path.display()
                ));
            }
            let draft = Draft::read(
                path,
                &text,
                *level,
                name,
                english,
                opts.angles,
                &mut warnings,
            )?;
            if draft.extra_sentences > 0 {
                several += 1;
            }
            poses.push(draft.finish(path, rel, order)?);
        }
    }
    if several > 0 {
        // Said once for the library: it is how every such file is read.
        warnings.push(format!(
            "{several} of {} files give some segment more than one correction sentence: the \
             first is spoken, the others are kept as comments in the pose file",
            poses.len()
        ));
    }
    for n in opts.english.keys() {
        if !poses.iter().any(|p| p.spec.name == *n) {
            return Err(ImportError::Layout {
                path: dir.into(),
                message: format!(
                    "an English name was given for {n:?}, but there is no such pose; poses: {}",
                    names(&poses)
                ),
            });
        }
    }
    // A name or alias that means two poses would make `PoseLibrary::get`
    // pick whichever comes first.
    for p in &poses {
        for a in &p.spec.aliases {
            if let Some(q) = poses.iter().find(|q| {
                q.spec.name != p.spec.name && (q.spec.name == *a || q.spec.aliases.contains(a))
            }) {
                return Err(ImportError::Layout {
                    path: dir.join(&p.source),
                    message: format!(
                        "its English name {a:?} is also the name of {}",
                        q.source.display()
                    ),
                });
            }
        }
    }
    Ok(Import { poses, warnings })
}

fn names(poses: &[ImportedPose]) -> String {
    poses
        .iter()
        .map(|p| p.spec.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A folder's entries: (name, path, is a folder), hidden ones left out
/// (`.git`, an editor's `.swp`), sorted by name.
fn entries(dir: &Path) -> Result<Vec<(String, PathBuf, bool)>, ImportError> {
    let read = |source| ImportError::Read {
        path: dir.into(),
        source,
    };
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(read)? {
        let e = e.map_err(read)?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let path = e.path();
        // Follows a symlink: a lab may link its library's levels in.
        out.push((name, path.clone(), path.is_dir()));
    }
    out.sort();
    Ok(out)
}

/// The level a folder stands for: `level_1` to `level_3`.
pub fn level_of(folder: &str) -> Result<u8, String> {
    let bad = || {
        format!(
            "folder {folder:?} is not a level folder: the library's folders are level_1, \
             level_2 and level_3 (tutor has three levels)"
        )
    };
    let n = folder
        .get(..6)
        .filter(|p| p.eq_ignore_ascii_case("level_"))
        .map(|_| &folder[6..])
        .ok_or_else(bad)?;
    match n.parse::<u8>() {
        Ok(l @ 1..=3) if n.len() == 1 => Ok(l),
        _ => Err(bad()),
    }
}

/// The pose name in a file name `<name>_pose.JSON` (the extension in any
/// case), lowercased; `None` for a file that is not a pose file. A pose
/// file whose name cannot be a pose's name is an error.
pub fn pose_name(file: &str) -> Result<Option<String>, String> {
    let Some(stem) = file
        .len()
        .checked_sub(5)
        .filter(|&i| file.is_char_boundary(i) && file[i..].eq_ignore_ascii_case(".json"))
        .map(|i| &file[..i])
    else {
        return Ok(None);
    };
    let Some(name) = stem
        .len()
        .checked_sub(5)
        .filter(|&i| stem.is_char_boundary(i) && stem[i..].eq_ignore_ascii_case("_pose"))
        .map(|i| stem[..i].to_ascii_lowercase())
    else {
        return Ok(None);
    };
    // The name is a file name (`<name>.toml`), a word in tool calls and a
    // motion sequence's name: one plain token.
    let ok = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-';
    if name.is_empty() || name.len() > pose::MAX_SEQUENCE_NAME || !name.chars().all(ok) {
        return Err(format!(
            "the pose name {name:?} (from the file name) is not 1 to {} ASCII letters, digits, \
             '_' or '-'",
            pose::MAX_SEQUENCE_NAME
        ));
    }
    Ok(Some(name))
}

fn paper_english(name: &str) -> Option<&'static str> {
    PAPER_NAMES
        .iter()
        .find(|(it, _, _)| *it == name)
        .map(|(_, en, _)| *en)
}

fn paper_display_it(name: &str) -> Option<&'static str> {
    PAPER_NAMES
        .iter()
        .find(|(it, _, _)| *it == name)
        .map(|(_, _, d)| *d)
}

/// One file's content, checked, before it becomes pose-file text.
#[derive(Debug, Clone)]
pub struct Draft {
    pub name: String,
    pub level: u8,
    pub english: Option<String>,
    /// In tutor's convention.
    pub targets: BTreeMap<Joint, f64>,
    /// As the file gave them, for the comments beside the targets.
    pub file_values: BTreeMap<Joint, f64>,
    /// Per scored joint: (English sentences, Italian sentences), the first
    /// of each spoken.
    pub corrections: BTreeMap<Joint, (Vec<String>, Vec<String>)>,
    pub critical: BTreeMap<Joint, Vec<String>>,
    pub gestures: BTreeMap<Joint, Vec<String>>,
    /// Segments with more than one correction sentence in a language.
    pub extra_sentences: usize,
}

impl Draft {
    /// Reads one file's text. `path` names it in errors and warnings.
    pub fn read(
        path: &Path,
        text: &str,
        level: u8,
        name: &str,
        english: Option<&str>,
        angles: Angles,
        warnings: &mut Vec<String>,
    ) -> Result<Self, ImportError> {
        let field = |field: &str, message: String| ImportError::Field {
            path: path.into(),
            field: field.into(),
            message,
        };
        let root: Value = serde_json::from_str(text).map_err(|e| ImportError::Json {
            path: path.into(),
            message: e.to_string(),
        })?;
        let Value::Object(root) = root else {
            return Err(field("(top)", "is not a JSON object".into()));
        };
        for k in root.keys().filter(|k| !FIELDS.contains(&k.as_str())) {
            warnings.push(format!(
                "{}: field {k:?} is not one of the library's ({}), left out",
                path.display(),
                FIELDS.join(", ")
            ));
        }
        let value = object(&root, "value", true).map_err(|m| field("value", m))?;
        let mut targets = BTreeMap::new();
        let mut file_values = BTreeMap::new();
        for (seg, v) in value {
            let f = format!("value.{seg}");
            let j = joint(seg).map_err(|m| field(&f, m))?;
            let deg = v
                .as_f64()
                .ok_or_else(|| field(&f, format!("{v} is not a number of degrees")))?;
            if !TARGET_RANGE_DEG.contains(&deg) {
                return Err(field(
                    &f,
                    format!(
                        "{deg} is not an angle in degrees within {}..={} (a segment's angle \
                         against the image x axis)",
                        TARGET_RANGE_DEG.start(),
                        TARGET_RANGE_DEG.end()
                    ),
                ));
            }
            targets.insert(j, angles.to_tutor(deg));
            file_values.insert(j, deg);
        }
        if targets.is_empty() {
            return Err(field("value", "has no segment: nothing to score".into()));
        }
        let ins = object(&root, "ins", true).map_err(|m| field("ins", m))?;
        for k in ins.keys().filter(|k| *k != "english" && *k != "italian") {
            warnings.push(format!(
                "{}: ins.{k} is not english or italian, left out",
                path.display()
            ));
        }
        let en = per_segment(path, ins, "ins.english", "english", true)?;
        let it = per_segment(path, ins, "ins.italian", "italian", true)?;
        let mut corrections = BTreeMap::new();
        let mut extra = 0;
        for &j in targets.keys() {
            let n = j.name();
            let e = en.get(&j).cloned().unwrap_or_default();
            let i = it.get(&j).cloned().unwrap_or_default();
            match (e.is_empty(), i.is_empty()) {
                (true, true) => {
                    return Err(field(
                        &format!("ins.english.{n}"),
                        format!(
                            "missing, and ins.italian.{n} too: value.{n} is scored, so it needs \
                             a correction in both languages"
                        ),
                    ))
                }
                (true, false) | (false, true) => {
                    let (missing, has) = if e.is_empty() {
                        ("english", "italian")
                    } else {
                        ("italian", "english")
                    };
                    return Err(field(
                        &format!("ins.{missing}.{n}"),
                        format!(
                            "missing, but ins.{has}.{n} has one: value.{n} is scored, so it needs \
                             a correction in both languages (a session in one would otherwise \
                             speak the other)"
                        ),
                    ));
                }
                (false, false) => {}
            }
            if e.len() > 1 || i.len() > 1 {
                extra += 1;
            }
            corrections.insert(j, (e, i));
        }
        let unscored = |what: &str, j: Joint| {
            format!(
                "{}: {what}.{} left out: value.{} is missing, so the segment is not scored",
                path.display(),
                j.name(),
                j.name()
            )
        };
        let said: std::collections::BTreeSet<&Joint> = en.keys().chain(it.keys()).collect();
        for j in said {
            if !targets.contains_key(j) {
                warnings.push(unscored("ins", *j));
            }
        }
        let critical_in = per_segment(path, &root, "critical_joints", "critical_joints", false)?;
        let mut critical = BTreeMap::new();
        for (j, phrases) in critical_in {
            if !targets.contains_key(&j) {
                return Err(field(
                    &format!("critical_joints.{}", j.name()),
                    format!(
                        "names a segment with no target (value.{} is missing): a critical joint \
                         must be scored",
                        j.name()
                    ),
                ));
            }
            critical.insert(j, phrases);
        }
        let gestures_in = per_segment(path, &root, "show_correction", "show_correction", false)?;
        let mut gestures = BTreeMap::new();
        for (j, names) in gestures_in {
            if !targets.contains_key(&j) {
                warnings.push(unscored("show_correction", j));
                continue;
            }
            for (k, g) in names.iter().enumerate() {
                pose::check_sequence_name(&format!("show_correction.{}[{k}]", j.name()), g)
                    .map_err(|m| field(&format!("show_correction.{}[{k}]", j.name()), m))?;
            }
            if !names.is_empty() {
                gestures.insert(j, names);
            }
        }
        let english = english
            .map(|e| e.trim().to_lowercase())
            .filter(|e| !e.is_empty());
        Ok(Self {
            name: name.into(),
            level,
            english,
            targets,
            file_values,
            corrections,
            critical,
            gestures,
            extra_sentences: extra,
        })
    }

    /// The English alias, unless it is the name itself (`cactus`).
    fn alias(&self) -> Option<&str> {
        self.english.as_deref().filter(|e| *e != self.name)
    }

    /// The pose file's text, with `order` inside the level.
    pub fn render(&self, source: &Path, order: u8) -> String {
        let q = quote;
        let mut s = String::new();
        let en_name = self.english.as_deref().unwrap_or(&self.name);
        let display_en = format!("{en_name} pose");
        let display_it = paper_display_it(&self.name)
            .map(String::from)
            .unwrap_or_else(|| format!("posizione {}", self.name));
        let _ = writeln!(
            s,
            "# Imported by `tutor poses import` from {} (the paper's pose library).",
            comment(&source.display().to_string())
        );
        s.push_str(
            "# Angles: degrees against the image x axis, y up; see engine/src/trainer/angles.rs.\n",
        );
        if self
            .file_values
            .iter()
            .any(|(j, f)| self.targets.get(j) != Some(f))
        {
            s.push_str(
                "# The paper's angles are atan2(y1 - y2, x1 - x2) on image pixels: ours = 180 - theirs.\n",
            );
        }
        let _ = writeln!(s, "name = {}", q(&self.name));
        let _ = writeln!(s, "level = {}", self.level);
        let _ = writeln!(s, "order = {order}");
        let aliases: Vec<String> = self.alias().map(q).into_iter().collect();
        let _ = writeln!(s, "aliases = [{}]", aliases.join(", "));
        s.push_str("# The segments of the file's critical_joints.\n");
        let keys: Vec<String> = self.critical.keys().map(|j| q(j.name())).collect();
        let _ = writeln!(s, "key_joints = [{}]", keys.join(", "));
        let _ = write!(
            s,
            "\n[display]\nen = {}\nit = {}\n",
            q(&display_en),
            q(&display_it)
        );
        let _ = write!(
            s,
            "\n[instruction]\nen = {}\nit = {}\n",
            q(&format!("Copy my {display_en} and hold it still.")),
            q(&format!("Imita la mia {display_it} e tienila ferma."))
        );
        let missing: Vec<&str> = Joint::ALL
            .iter()
            .filter(|j| !self.targets.contains_key(j))
            .map(|j| j.name())
            .collect();
        s.push_str("\n[targets]\n");
        if !missing.is_empty() {
            let _ = writeln!(
                s,
                "# Not in the file, so not scored: {}.",
                missing.join(", ")
            );
        }
        for (j, v) in &self.targets {
            match self.file_values.get(j) {
                Some(f) if f != v => {
                    let _ = writeln!(s, "{} = {v}  # the file's {f}", j.name());
                }
                _ => {
                    let _ = writeln!(s, "{} = {v}", j.name());
                }
            }
        }
        for (j, (en, it)) in &self.corrections {
            let _ = write!(
                s,
                "\n[corrections.{}]\nen = {}\nit = {}\n",
                j.name(),
                q(&en[0]),
                q(&it[0])
            );
            for (lang, rest) in [("en", &en[1..]), ("it", &it[1..])] {
                for r in rest {
                    let _ = writeln!(s, "# also in the file ({lang}), not spoken: {}", comment(r));
                }
            }
        }
        if !self.gestures.is_empty() {
            s.push_str("\n# The robot's motion sequences that show each correction (show_correction).\n[gestures]\n");
            for (j, g) in &self.gestures {
                let names: Vec<String> = g.iter().map(|n| q(n)).collect();
                let _ = writeln!(s, "{} = [{}]", j.name(), names.join(", "));
            }
        }
        if !self.critical.is_empty() {
            s.push_str("\n# The file's critical_joints phrases, as written (not scored).\n[critical_joints]\n");
            for (j, p) in &self.critical {
                let phrases: Vec<String> = p.iter().map(|t| q(t)).collect();
                let _ = writeln!(s, "{} = [{}]", j.name(), phrases.join(", "));
            }
        }
        let _ = write!(
            s,
            "\n# iCub shows the pose by playing the motion sequence named after it.\n[icub]\nsequence = {}\n",
            q(&self.name)
        );
        s
    }

    /// The pose file: rendered, then read back by [`pose::parse`] as a
    /// library reads it. `path` names the source in errors, `rel` in the file.
    pub fn finish(&self, path: &Path, rel: &Path, order: u8) -> Result<ImportedPose, ImportError> {
        let file_name = format!("{}.toml", self.name);
        let toml = self.render(rel, order);
        let spec = pose::parse(Path::new(&file_name), &toml).map_err(|e| ImportError::Layout {
            path: path.into(),
            message: format!("the pose file made from it is refused: {e}"),
        })?;
        Ok(ImportedPose {
            source: rel.into(),
            file_name,
            toml,
            spec,
        })
    }
}

/// A TOML basic string, escaped.
fn quote(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Text for one comment line: no line breaks.
fn comment(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

fn joint(seg: &str) -> Result<Joint, String> {
    Joint::from_name(seg).ok_or_else(|| {
        let all: Vec<&str> = Joint::ALL.iter().map(|j| j.name()).collect();
        format!("{seg:?} is not a segment; segments: {}", all.join(", "))
    })
}

/// `obj[key]` as an object; absent is an error when `required`, else empty.
fn object<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
    required: bool,
) -> Result<&'a Map<String, Value>, String> {
    static EMPTY: std::sync::OnceLock<Map<String, Value>> = std::sync::OnceLock::new();
    match obj.get(key) {
        Some(Value::Object(m)) => Ok(m),
        None | Some(Value::Null) if !required => Ok(EMPTY.get_or_init(Map::new)),
        None => Err("is missing".into()),
        Some(v) => Err(format!("is {}, not an object of segments", kind(v))),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

/// `obj[key]`: segment → list of strings (a lone string is a list of one),
/// blank strings dropped. `field` names it in errors (`ins.english`).
fn per_segment(
    path: &Path,
    obj: &Map<String, Value>,
    field: &str,
    key: &str,
    required: bool,
) -> Result<BTreeMap<Joint, Vec<String>>, ImportError> {
    let err = |f: String, message: String| ImportError::Field {
        path: path.into(),
        field: f,
        message,
    };
    let m = object(obj, key, required).map_err(|m| err(field.into(), m))?;
    let mut out = BTreeMap::new();
    for (seg, v) in m {
        let f = format!("{field}.{seg}");
        let j = joint(seg).map_err(|m| err(f.clone(), m))?;
        let items: Vec<&Value> = match v {
            Value::Array(a) => a.iter().collect(),
            Value::String(_) => vec![v],
            other => return Err(err(f, format!("is {}, not a list of strings", kind(other)))),
        };
        let mut texts = Vec::new();
        for (i, item) in items.into_iter().enumerate() {
            let Value::String(t) = item else {
                return Err(err(
                    format!("{f}[{i}]"),
                    format!("is {}, not a string", kind(item)),
                ));
            };
            let t = t.trim();
            if !t.is_empty() {
                texts.push(t.to_string());
            }
        }
        out.insert(j, texts);
    }
    Ok(out)
}

#[cfg(test)]
#[path = "import_tests.rs"]
mod tests;
