//! `tutor poses import DIR`: the paper's pose library
//! (`DIR/level_N/<name>_pose.JSON`) as pose files a session reads with
//! `--poses`; `tutor poses list`: what a library holds.

use crate::wiring::home::Home;
use anyhow::{anyhow, bail, Context, Result};
use clap::Subcommand;
use std::path::{Path, PathBuf};
use tutor_engine::trainer::import::{import_dir, Angles, ImportOptions};
use tutor_engine::trainer::{pose, PoseLibrary, PoseSpec};
use tutor_engine::util::{read_regular, write_atomic};

#[derive(Subcommand)]
pub enum PosesCommand {
    /// Convert the paper's pose library (DIR/level_N/<name>_pose.JSON) into
    /// pose files, one <name>.toml each, for `tutor session --poses OUT`.
    /// Every file is read and checked before any is written
    Import {
        /// The library folder: the one holding level_1, level_2 and level_3
        dir: PathBuf,
        /// Where the pose files go [default: $TUTOR_HOME/poses]
        #[arg(long, value_name = "OUT_DIR")]
        out: Option<PathBuf>,
        /// Replace pose files already there with different content
        #[arg(long)]
        force: bool,
        /// An English name (alias) for a pose, NAME=ENGLISH; repeatable. The
        /// paper's nine poses have theirs; any other gets none without it
        #[arg(long = "alias", value_name = "NAME=ENGLISH", value_parser = parse_alias)]
        aliases: Vec<(String, String)>,
        /// The files' angle convention: `paper` is atan2(y1 - y2, x1 - x2) on
        /// image pixels, converted to tutor's (180 - theirs); `tutor` takes
        /// them as they are
        #[arg(long, value_enum, default_value_t = AnglesArg::Paper)]
        angles: AnglesArg,
    },
    /// The poses of a library: level, order, name, aliases, scored joints
    /// and how the robot shows each
    List {
        /// A pose files directory [default: the built-in poses]
        #[arg(long)]
        poses: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AnglesArg {
    Paper,
    Tutor,
}

fn parse_alias(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((n, e)) if !n.trim().is_empty() && !e.trim().is_empty() => {
            Ok((n.trim().to_lowercase(), e.trim().to_string()))
        }
        _ => Err(format!("{s:?}: give NAME=ENGLISH, e.g. ponte=bridge")),
    }
}

pub fn run(home: &Home, cmd: PosesCommand) -> Result<()> {
    match cmd {
        PosesCommand::Import {
            dir,
            out,
            force,
            aliases,
            angles,
        } => {
            let opts = ImportOptions {
                english: aliases.into_iter().collect(),
                angles: match angles {
                    AnglesArg::Paper => Angles::Paper,
                    AnglesArg::Tutor => Angles::Tutor,
                },
            };
            import(home, &dir, out, force, &opts)
        }
        PosesCommand::List { poses } => list(poses.as_deref()),
    }
}

/// What becomes of one pose file.
enum Plan {
    New,
    Same,
    Replace,
}

fn import(
    home: &Home,
    dir: &Path,
    out: Option<PathBuf>,
    force: bool,
    opts: &ImportOptions,
) -> Result<()> {
    let out = out.unwrap_or_else(|| home.root.join("poses"));
    let imp = import_dir(dir, opts)?;
    for w in &imp.warnings {
        eprintln!("warning: {w}");
        tracing::debug!(warning = %w, "pose import");
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    // Decide every file before writing one: a refusal leaves the folder as
    // it was.
    let mut plans = Vec::new();
    let mut differ = Vec::new();
    for p in &imp.poses {
        let path = out.join(&p.file_name);
        let plan = if path.symlink_metadata().is_ok() {
            let old = read_regular(&path).with_context(|| {
                format!("{} exists and cannot be read as a file", path.display())
            })?;
            if old == p.toml {
                Plan::Same
            } else {
                differ.push(path.display().to_string());
                Plan::Replace
            }
        } else {
            Plan::New
        };
        plans.push((path, plan));
    }
    if !differ.is_empty() && !force {
        bail!(
            "{} already exist with other content (nothing was written): {}; \
             --force replaces them",
            if differ.len() == 1 {
                "a pose file"
            } else {
                "pose files"
            },
            differ.join(", ")
        );
    }
    for (p, (path, plan)) in imp.poses.iter().zip(&plans) {
        if !matches!(plan, Plan::Same) {
            write_atomic(path, p.toml.as_bytes())?;
        }
        // What is on disk is what a session will read: read it back the
        // way a library does.
        let text =
            read_regular(path).with_context(|| format!("reading back {}", path.display()))?;
        pose::parse(path, &text).map_err(|e| anyhow!("reading back what was written: {e}"))?;
        let what = match plan {
            Plan::New => "wrote",
            Plan::Same => "unchanged",
            Plan::Replace => "replaced",
        };
        println!(
            "{what:<9} {}  {}  (from {})",
            path.display(),
            describe(&p.spec),
            p.source.display()
        );
    }
    let ours: Vec<&str> = imp.poses.iter().map(|p| p.file_name.as_str()).collect();
    let mut others: Vec<String> = std::fs::read_dir(&out)
        .with_context(|| format!("listing {}", out.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml") && !ours.contains(&n.as_str()))
        .collect();
    others.sort();
    if !others.is_empty() {
        eprintln!(
            "warning: {} also holds {}, which a session with --poses {} loads too",
            out.display(),
            others.join(", "),
            out.display()
        );
    }
    let lib = PoseLibrary::load(&out).map_err(|e| {
        anyhow!(
            "the pose files were written, but {} does not load as a pose library: {e}",
            out.display()
        )
    })?;
    println!(
        "{} poses from {} in {} ({} in the folder). Run a session on them:\n  \
         tutor session --poses {} --script data/scripts/new_user.jsonl\n  \
         (or --interactive to talk to it yourself)",
        imp.poses.len(),
        dir.display(),
        out.display(),
        lib.all().len(),
        shell_word(&out.display().to_string())
    );
    Ok(())
}

/// One line about a pose: where it is, what it scores, how it is shown.
fn describe(p: &PoseSpec) -> String {
    let aliases = if p.aliases.is_empty() {
        "no alias".to_string()
    } else {
        p.aliases.join(", ")
    };
    let gestures: usize = p.gestures.values().map(Vec::len).sum();
    let shown = match &p.icub {
        Some(i) => match (&i.sequence, i.parts.len()) {
            (Some(s), 0) => format!("sequence {s}"),
            (Some(s), n) => format!("{n} parts, then sequence {s}"),
            (None, n) => format!("{n} parts"),
        },
        None => "not shown".into(),
    };
    format!(
        "level {} #{} {} ({aliases}); {} of 9 joints scored, key: {}; {gestures} gestures; shown by {shown}",
        p.level,
        p.order,
        p.name,
        p.scored().len(),
        if p.key_joints.is_empty() {
            "none".to_string()
        } else {
            p.key_joints.join(", ")
        }
    )
}

fn list(dir: Option<&Path>) -> Result<()> {
    let lib = match dir {
        Some(d) => PoseLibrary::load(d)?,
        None => PoseLibrary::embedded(),
    };
    for p in lib.all() {
        println!("{}", describe(p));
    }
    Ok(())
}

/// `s` as one word for a POSIX shell, quoted only when it needs to be.
fn shell_word(s: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "/._-+:=@%,".contains(c);
    if !s.is_empty() && s.chars().all(plain) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn aliases_and_shell_words() {
        assert_eq!(
            super::parse_alias("Ponte=bridge"),
            Ok(("ponte".into(), "bridge".into()))
        );
        assert!(super::parse_alias("ponte").is_err());
        assert!(super::parse_alias("=bridge").is_err());
        assert_eq!(super::shell_word("/tmp/h/poses"), "/tmp/h/poses");
        assert_eq!(super::shell_word("/tmp/my poses"), "'/tmp/my poses'");
        assert_eq!(super::shell_word("it's"), "'it'\\''s'");
    }
}
