//! `tutor poses import` on a library in the paper's layout (our own fixture,
//! `tests/fixtures/paper_poses`), and a scripted session on what it wrote:
//! the pose shown by its motion sequence, the correction's gesture at the
//! simulated robot, the session to its end.

mod common;

use common::*;
use std::path::Path;
use tutor_engine::robot::{Action, RobotReport};
use tutor_engine::trainer::Joint;
use tutor_engine::SessionEvent;

const LIBRARY: &str = "tests/fixtures/paper_poses";

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn an_imported_library_runs_a_session_whose_corrections_play_gestures() {
    let home = scratch("poses-session");
    let out = home.join("paper");
    let o = run(
        &["poses", "import", LIBRARY, "--out", out.to_str().unwrap()],
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stdout(&o);
    assert_eq!(
        said.lines().filter(|l| l.starts_with("wrote ")).count(),
        9,
        "{said}"
    );
    assert!(
        said.contains(&format!("tutor session --poses {}", out.display())),
        "{said}"
    );
    assert!(
        stderr(&o).contains("README.md: not a level folder, left out"),
        "{}",
        stderr(&o)
    );
    let script = home.join("paper.jsonl");
    std::fs::write(
        &script,
        concat!(
            "{\"meta\": {\"title\": \"imported library\", \"lang\": \"en\"}}\n",
            "{\"say\": \"Hello, I am Ada.\", \"expect\": \"identify\"}\n",
            "{\"say\": \"I swim on Mondays.\"}\n",
            "{\"say\": \"No, I have never done yoga.\"}\n",
            "{\"say\": \"Ready, let's start.\", \"expect\": \"show_pose\"}\n",
            "{\"frames\": {\"synth\": {\"seconds\": 18, \"fps\": 2, \"errors\": {\"left_elbow\": 70}, \"fix_after_s\": 6, \"seed\": 4}}}\n",
            "{\"say\": \"I want to stop now.\", \"expect\": \"feedback\"}\n",
            "{\"say\": \"It was great, goodbye!\", \"expect\": \"goodbye\"}\n",
        ),
    )
    .unwrap();
    // Stages by code: the fake model is never asked for anything.
    let replies = home.join("replies.jsonl");
    std::fs::write(&replies, "").unwrap();
    let o = run(
        &[
            "session",
            "--script",
            script.to_str().unwrap(),
            "--poses",
            out.to_str().unwrap(),
            "--fake-llm",
            replies.to_str().unwrap(),
            "--robot",
            "sim",
            "--no-ingest",
        ],
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let ev = events(&o);
    let acted: Vec<&Action> = ev
        .iter()
        .filter_map(|e| match e {
            SessionEvent::Robot {
                report: RobotReport::Done { action, .. },
                ..
            } => Some(action),
            _ => None,
        })
        .collect();
    assert!(
        acted.iter().any(
            |a| matches!(a, Action::ShowPose { pose, sequence: Some(s), .. }
            if pose == "aeroplano" && s == "aeroplano")
        ),
        "{acted:?}"
    );
    assert!(
        ev.iter().any(|e| matches!(e, SessionEvent::Correction { pose, joint: Joint::LeftElbow, .. } if pose == "aeroplano")),
        "no correction of the left elbow"
    );
    assert!(
        acted
            .iter()
            .any(|a| matches!(a, Action::Gesture { name } if name == "aeroplano_armL")),
        "the correction's gesture did not reach the robot: {acted:?}"
    );
    assert!(ev.iter().any(
        |e| matches!(e, SessionEvent::PoseEnd { pose, success: true, .. } if pose == "aeroplano")
    ));
    let report = last_json(&o);
    assert_eq!(report["poses"][0]["pose"], "aeroplano", "{report}");
    assert_eq!(report["summary_written"], true, "{report}");
    assert_eq!(report["body"]["refused"], 0, "{report}");
    assert!(report["turns"].as_u64().unwrap() >= 6, "{report}");
    // The library lists as it was imported.
    let o = run(&["poses", "list", "--poses", out.to_str().unwrap()], &home);
    assert!(o.status.success(), "{}", stderr(&o));
    let list = stdout(&o);
    assert_eq!(list.lines().count(), 9, "{list}");
    assert!(
        list.contains("level 1 #2 granchio (crab); 8 of 9 joints scored"),
        "{list}"
    );
}

#[test]
fn an_import_never_overwrites_a_different_file_without_force() {
    let home = scratch("poses-force");
    // By default the pose files go under the home.
    let o = run(&["poses", "import", LIBRARY], &home);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = home.join("poses");
    let albero = out.join("albero.toml");
    assert!(albero.is_file());
    let o = run(&["poses", "import", LIBRARY], &home);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o)
            .lines()
            .filter(|l| l.starts_with("unchanged "))
            .count(),
        9,
        "{}",
        stdout(&o)
    );
    let edited = std::fs::read_to_string(&albero)
        .unwrap()
        .replace("left_knee = 158", "left_knee = 150");
    std::fs::write(&albero, &edited).unwrap();
    std::fs::remove_file(out.join("cactus.toml")).unwrap();
    let o = run(&["poses", "import", LIBRARY], &home);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("albero.toml") && e.contains("--force") && e.contains("nothing was written"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&albero).unwrap(), edited);
    assert!(!out.join("cactus.toml").exists(), "nothing written");
    let o = run(&["poses", "import", LIBRARY, "--force"], &home);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("replaced"), "{}", stdout(&o));
    assert!(std::fs::read_to_string(&albero)
        .unwrap()
        .contains("left_knee = 158  # the file's 22\n"));
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| !e.file_name().to_string_lossy().ends_with(".toml"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_bad_library_is_refused_by_file_field_and_range_and_nothing_is_written() {
    let home = scratch("poses-bad");
    let lib = home.join("lib");
    copy_dir(&common::repo().join(LIBRARY), &lib);
    let f = lib.join("level_2/fenicottero_pose.JSON");
    let text = std::fs::read_to_string(&f)
        .unwrap()
        .replace("\"right_knee\": 160.0", "\"right_knee\": 200.0");
    std::fs::write(&f, text).unwrap();
    let out = home.join("out");
    let o = run(
        &[
            "poses",
            "import",
            lib.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &home,
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("level_2/fenicottero_pose.JSON: value.right_knee: 200 is not an angle in degrees within -180..=180"),
        "{e}"
    );
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none());
    // A folder that is not a level.
    std::fs::rename(lib.join("level_3"), lib.join("level_4")).unwrap();
    let o = run(&["poses", "import", lib.to_str().unwrap()], &home);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("level_4\" is not a level folder"),
        "{}",
        stderr(&o)
    );
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}
