//! A session on a library imported from the paper's layout (our own fixture
//! in `tests/fixtures/paper_poses`): the pose is shown by its motion
//! sequence, a correction plays the corrected joint's gestures, and a pose
//! without a neck is scored and held without it.

use std::path::Path;
use tutor_engine::agent::prompts::Prompts;
use tutor_engine::agent::{Manager, ManagerConfig, StageDecider};
use tutor_engine::memory::recall::SummaryRecall;
use tutor_engine::robot::{Action, SimRobot};
use tutor_engine::session::script::Script;
use tutor_engine::session::{Runner, SessionConfig, SessionEvent};
use tutor_engine::testing::{FakeLlm, Scratch};
use tutor_engine::trainer::import::{import_dir, ImportOptions};
use tutor_engine::trainer::{Joint, PoseLibrary, TrainerConfig};

fn imported(dir: &Path) -> PoseLibrary {
    let lib = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/paper_poses");
    let imp = import_dir(&lib, &ImportOptions::default()).unwrap();
    for p in &imp.poses {
        std::fs::write(dir.join(&p.file_name), &p.toml).unwrap();
    }
    PoseLibrary::load(dir).unwrap()
}

#[test]
fn a_session_on_an_imported_library_plays_the_correction_gestures() {
    let home = Scratch::new("engine-test-imported");
    let poses_dir = home.join("poses");
    std::fs::create_dir_all(&poses_dir).unwrap();
    let poses = imported(&poses_dir);
    let manager = Manager::new(
        Box::new(FakeLlm::new(Vec::<serde_json::Value>::new())),
        Prompts::embedded(),
        poses,
        Box::new(SummaryRecall::new(&home.join("memories"))),
        ManagerConfig {
            stages: StageDecider::Code,
            ..Default::default()
        },
    );
    let cfg = SessionConfig {
        memories: home.join("memories"),
        trainer: TrainerConfig::default(),
        summary_attempts: 1,
        second_reader: false,
    };
    let script = Script::parse(
        Path::new("imported.jsonl"),
        concat!(
            "{\"say\": \"Hello, I am Ada.\"}\n",
            "{\"say\": \"I swim on Mondays.\"}\n",
            "{\"say\": \"No, I have never done yoga.\"}\n",
            "{\"say\": \"Ready, let's start.\"}\n",
            "{\"frames\": {\"synth\": {\"seconds\": 18, \"fps\": 2, \"errors\": {\"left_elbow\": 70}, \"fix_after_s\": 6, \"seed\": 4}}}\n",
            "{\"say\": \"Next one please.\"}\n",
            "{\"frames\": {\"synth\": {\"seconds\": 14, \"fps\": 2, \"seed\": 5}}}\n",
            "{\"say\": \"I want to stop now.\"}\n",
            "{\"say\": \"It was great, goodbye!\"}\n",
        ),
    )
    .unwrap();
    let sim = SimRobot::new();
    let body = sim.handle();
    let mut events = Vec::new();
    let mut emit = |ev: &SessionEvent| events.push(ev.clone());
    let report = Runner::new(manager, cfg, &mut emit)
        .unwrap()
        .with_robot(Box::new(sim))
        .run(&script)
        .unwrap();
    let acted: Vec<Action> = body.records().into_iter().map(|r| r.action).collect();
    // Level 1 in name order: the airplane, then the crab (no neck).
    let shown: Vec<(&str, Option<&str>, usize)> = acted
        .iter()
        .filter_map(|a| match a {
            Action::ShowPose {
                pose,
                sequence,
                moves,
            } => Some((pose.as_str(), sequence.as_deref(), moves.len())),
            _ => None,
        })
        .collect();
    assert_eq!(
        shown,
        [
            ("aeroplano", Some("aeroplano"), 0),
            ("granchio", Some("granchio"), 0)
        ],
        "{acted:?}"
    );
    let corrected: Vec<Joint> = events
        .iter()
        .filter_map(|e| match e {
            SessionEvent::Correction { joint, pose, .. } if pose == "aeroplano" => Some(*joint),
            _ => None,
        })
        .collect();
    assert!(corrected.contains(&Joint::LeftElbow), "{corrected:?}");
    let gestures: Vec<&str> = acted
        .iter()
        .filter_map(|a| match a {
            Action::Gesture { name } => Some(name.as_str()),
            _ => None,
        })
        .collect();
    assert!(gestures.contains(&"aeroplano_armL"), "{gestures:?}");
    // The gesture follows the words and the look at the user.
    let i = acted
        .iter()
        .position(|a| matches!(a, Action::Gesture { .. }))
        .unwrap();
    assert!(matches!(acted[i - 1], Action::Look { .. }), "{acted:?}");
    assert_eq!(body.state().gestures, gestures.len());
    let ends: Vec<(&str, bool)> = events
        .iter()
        .filter_map(|e| match e {
            SessionEvent::PoseEnd { pose, success, .. } => Some((pose.as_str(), *success)),
            _ => None,
        })
        .collect();
    assert_eq!(ends, [("aeroplano", true), ("granchio", true)]);
    // The crab has no neck: never scored, in every frame.
    for e in &events {
        if let SessionEvent::Frame { pose, errors, .. } = e {
            if pose == "granchio" {
                assert_eq!(errors[&Joint::Neck], None);
            }
        }
    }
    assert!(report.summary_written, "{report:?}");
}
