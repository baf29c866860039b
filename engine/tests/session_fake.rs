//! A whole session on the scripted FAKE model: the state machine, the trainer
//! and the memory dataset, deterministically.

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use tutor_engine::agent::prompts::Prompts;
use tutor_engine::agent::{Manager, ManagerConfig};
use tutor_engine::memory::recall::SummaryRecall;
use tutor_engine::session::event::FaceSeen;
use tutor_engine::session::script::Script;
use tutor_engine::session::{Runner, SessionConfig, SessionEvent, SessionReport};
use tutor_engine::testing::{FakeLlm, Scratch};
use tutor_engine::trainer::{Joint, PoseLibrary, TrainerConfig};

/// A fresh memories folder, removed when the test ends.
fn home(name: &str) -> Scratch {
    Scratch::new(&format!("engine-test-{name}"))
}

fn summary_reply() -> Value {
    json!({"hobbies": "cycling", "current_sports": "football twice a week", "past_sports": "none",
           "yoga_experience": "never", "difficulties": "balance in the tree pose", "feedback": "liked it", "other": "none"})
}

/// A manager on the fake model's `replies` and a session config over `memories`.
fn fake_session(
    replies: Vec<Value>,
    memories: &Path,
    summary_attempts: u32,
) -> (Manager, SessionConfig) {
    let manager = Manager::new(
        Box::new(FakeLlm::new(replies)),
        Prompts::embedded(),
        PoseLibrary::embedded(),
        Box::new(SummaryRecall::new(memories)),
        ManagerConfig {
            stages: tutor_engine::agent::StageDecider::Model,
            ..Default::default()
        },
    );
    let cfg = SessionConfig {
        memories: memories.into(),
        trainer: TrainerConfig::default(),
        summary_attempts,
        second_reader: false,
    };
    (manager, cfg)
}

fn run(script: &str, replies: Vec<Value>, memories: &Path) -> (SessionReport, Vec<SessionEvent>) {
    let script = Script::parse(Path::new("test.jsonl"), script).unwrap();
    let (manager, cfg) = fake_session(replies, memories, 2);
    let mut events = Vec::new();
    let mut emit = |ev: &SessionEvent| events.push(ev.clone());
    let report = Runner::new(manager, cfg, &mut emit)
        .unwrap()
        .run(&script)
        .unwrap();
    (report, events)
}

#[test]
fn a_session_refuses_a_tolerance_scoring_cannot_use() {
    let h = home("bad-tolerance");
    for t in [f64::NAN, f64::INFINITY, 1000.0, 0.0, -5.0] {
        let (manager, mut cfg) = fake_session(replies(), h.path(), 2);
        cfg.trainer.tolerance_deg = t;
        let mut emit = |_: &SessionEvent| {};
        let e = Runner::new(manager, cfg, &mut emit).err().expect("refused");
        assert!(
            e.to_string().contains("tolerance_deg = ") && e.to_string().contains("(0, 90]"),
            "{t}: {e}"
        );
    }
    let none: Vec<_> = std::fs::read_dir(h.path())
        .map(|d| d.collect())
        .unwrap_or_default();
    assert!(none.is_empty(), "nothing written: {none:?}");
    assert_eq!(tutor_engine::trainer::parse_tolerance_deg("12.5"), Ok(12.5));
    for bad in ["1000", "NaN", "inf", "0", "-1", "90.01", "ten"] {
        let e = tutor_engine::trainer::parse_tolerance_deg(bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--tolerance") && e.contains("(0, 90]"),
            "{bad}: {e}"
        );
    }
}

const SCRIPT: &str = r#"
{"say": "Hi, I am Marco.", "expect": "identify"}
{"say": "I play football.", "expect": "profile"}
{"say": "Never did yoga.", "expect": "plan"}
{"say": "Ready!", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 14, "errors": {"left_elbow": 70}, "fix_after_s": 3, "seed": 1}}}
{"say": "Next one.", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 61, "fps": 1, "errors": {"left_knee": 60}, "seed": 2}}}
{"say": "I want to stop.", "expect": "feedback"}
{"say": "It was fun.", "expect": "goodbye"}
"#;

fn replies() -> Vec<Value> {
    vec![
        json!({"tool": "identify", "name": "Marco", "say": "Hi Marco!"}),
        json!({"tool": "profile", "say": "Do you do yoga?"}),
        json!({"tool": "plan", "level": 1, "say": "Level one it is."}),
        json!({"tool": "show_pose", "pose": "mountain", "say": "Mountain pose."}),
        json!({"tool": "show_pose", "pose": "tree", "say": "Tree pose."}),
        json!({"tool": "feedback", "say": "How was it?"}),
        json!({"tool": "goodbye", "say": "Bye Marco."}),
        summary_reply(),
    ]
}

#[test]
fn a_full_session_writes_the_memory_dataset() {
    let mem = home("full");
    let (report, events) = run(SCRIPT, replies(), &mem);
    assert_eq!(report.turns, 7);
    assert_eq!(report.interaction_success, 1.0);
    assert!(report.summary_written, "{:?}", report.summary_error);
    let dir = PathBuf::from(&report.session_dir);
    assert!(dir.starts_with(mem.join("marco")), "{}", dir.display());
    let chat = std::fs::read_to_string(dir.join("Raw_Chat.txt")).unwrap();
    assert!(
        chat.contains("user: Hi, I am Marco.") && chat.contains("tutor: Bye Marco."),
        "{chat}"
    );
    let meta = std::fs::read_to_string(dir.join("Meta_Performance.csv")).unwrap();
    let rows: Vec<&str> = meta.lines().collect();
    assert_eq!(rows.len(), 3, "{meta}");
    assert!(
        rows[1].starts_with("mountain,1,") && rows[2].starts_with("tree,0,"),
        "{meta}"
    );
    let perf = std::fs::read_to_string(dir.join("Raw_Performance.csv")).unwrap();
    assert!(perf.lines().count() > 60, "one row per frame");
    let summary = std::fs::read_to_string(dir.join("Summary.txt")).unwrap();
    assert!(
        summary.contains("Name: Marco") && summary.contains("Poses done: mountain"),
        "{summary}"
    );
    assert!(
        summary.contains("Poses failed: tree")
            && summary.contains("Current sports: football twice a week")
    );
    assert!(dir.join("session.log").is_file());
    // The worst joint got the spoken correction.
    assert!(events.iter().any(|e| matches!(
        e,
        SessionEvent::Correction {
            joint: Joint::LeftElbow,
            ..
        }
    )));
    assert!(events.iter().any(|e| matches!(
        e,
        SessionEvent::PoseEnd { pose, success: false, .. } if pose == "tree"
    )));
}

#[test]
fn an_illegal_call_is_refused_and_the_model_sees_why() {
    let mem = home("refuse");
    let script = r#"{"say": "Hello there.", "expect": "chat"}"#;
    let replies = vec![
        json!({"tool": "identify", "name": "Bob", "say": "Hi Bob!"}),
        json!({"tool": "chat", "say": "Hello! What is your name?"}),
        summary_reply(),
    ];
    let (report, events) = run(script, replies, &mem);
    assert_eq!(report.refusals, 1);
    assert_eq!(report.interaction_success, 1.0);
    let Some(SessionEvent::Turn {
        refusals,
        utterance,
        ..
    }) = events
        .iter()
        .find(|e| matches!(e, SessionEvent::Turn { .. }))
    else {
        panic!("no turn: {events:?}");
    };
    assert_eq!(refusals[0], "the name \"Bob\" is not in what the user said");
    assert_eq!(utterance, "Hello! What is your name?");
}

#[test]
fn a_returning_user_is_recalled_and_greeted_as_known() {
    let mem = home("returning");
    run(SCRIPT, replies(), &mem);
    let script = r#"{"face": "Marco"}
{"say": "Hello again!", "expect": "identify"}
{"say": "Ready.", "expect": "plan"}"#;
    let replies = vec![
        json!({"tool": "identify", "say": "Welcome back, Marco!"}),
        json!({"tool": "plan", "level": 2, "say": "Level two today."}),
        summary_reply(),
    ];
    let (report, events) = run(script, replies, &mem);
    let Some(SessionEvent::Face {
        seen: FaceSeen::Named {
            known, recalled, ..
        },
        ..
    }) = events
        .iter()
        .find(|e| matches!(e, SessionEvent::Face { .. }))
    else {
        panic!("no face: {events:?}");
    };
    assert!(*known);
    assert!(recalled
        .as_deref()
        .unwrap()
        .contains("football twice a week"));
    assert_eq!(report.interaction_success, 1.0);
    assert!(PathBuf::from(&report.session_dir).starts_with(mem.join("marco")));
}

#[test]
fn a_failing_summary_keeps_the_raw_files() {
    let mem = home("nosummary");
    let script = r#"{"say": "Hi, I am Ada.", "expect": "identify"}"#;
    // No reply left for the summary: every attempt fails.
    let (report, events) = run(
        script,
        vec![json!({"tool": "identify", "name": "Ada", "say": "Hi Ada!"})],
        &mem,
    );
    assert!(!report.summary_written);
    assert_eq!(
        events
            .iter()
            .filter(|e| matches!(e, SessionEvent::SummaryError { .. }))
            .count(),
        2
    );
    let dir = PathBuf::from(&report.session_dir);
    assert!(std::fs::read_to_string(dir.join("Raw_Chat.txt"))
        .unwrap()
        .contains("Hi Ada!"));
    assert!(!dir.join("Summary.txt").exists());
}

#[test]
fn hidden_key_joints_ask_the_user_to_step_into_view() {
    let mem = home("hidden");
    let script = r#"{"say": "I am Eva.", "expect": "identify"}
{"say": "Swimming.", "expect": "profile"}
{"say": "Go.", "expect": "plan"}
{"say": "Ready.", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 3, "hidden": ["left_knee"], "seed": 4}}}"#;
    let replies = vec![
        json!({"tool": "identify", "name": "Eva", "say": "Hi Eva!"}),
        json!({"tool": "profile", "say": "Sports?"}),
        json!({"tool": "plan", "level": 1, "say": "Level one."}),
        json!({"tool": "show_pose", "pose": "mountain", "say": "Mountain."}),
        summary_reply(),
    ];
    let (_, events) = run(script, replies, &mem);
    assert!(events
        .iter()
        .any(|e| matches!(e, SessionEvent::CantSee { .. })));
}

/// The console's controls on a runner: forced stages under the stage rules,
/// a pose skipped and repeated, a marked moment, all in the log.
#[test]
fn operator_controls_follow_the_stage_rules() {
    let memories = home("operator");
    let replies = vec![
        json!({"tool": "identify", "name": "Marco", "say": "Hi Marco."}),
        json!({"tool": "profile", "say": "Do you play sports?"}),
        json!({"tool": "plan", "level": 1, "say": "Level one then."}),
        json!({"tool": "show_pose", "pose": "tree", "say": "The tree."}),
        summary_reply(),
    ];
    let (manager, cfg) = fake_session(replies, &memories, 1);
    let mut events = Vec::new();
    let mut emit = |ev: &SessionEvent| events.push(ev.clone());
    let mut r = Runner::new(manager, cfg, &mut emit).unwrap();
    r.begin("operator", None).unwrap();
    use tutor_engine::agent::tools::Tool;
    // Before the greeting only identify and chat are legal.
    assert!(!r.force_stage(Tool::Plan).unwrap());
    let say = |text: &str| tutor_engine::session::script::ScriptLine {
        line: 1,
        event: tutor_engine::session::script::Event::Say {
            text: text.into(),
            expect: None,
        },
    };
    r.handle(&say("Hi, I am Marco."), Path::new("t")).unwrap();
    // Profiling is legal now: the forced turn runs and the model writes the words.
    assert!(r.force_stage(Tool::Profile).unwrap());
    assert!(r.force_stage(Tool::Plan).unwrap());
    assert!(r.force_stage(Tool::ShowPose).unwrap());
    assert_eq!(r.active_pose().map(|p| p.name.as_str()), Some("tree"));
    assert!(!r.force_stage(Tool::Goodbye).unwrap(), "not during a pose");
    r.mark("wobbly knee").unwrap();
    assert!(r.repeat_pose().unwrap());
    assert!(r.skip_pose().unwrap());
    assert!(r.active_pose().is_none());
    assert!(!r.skip_pose().unwrap(), "nothing left to skip");
    let report = r.finish().unwrap();
    assert_eq!(report.turns, 4);
    assert_eq!(report.poses.len(), 1);
    assert!(!report.poses[0].success, "a skipped pose is not held");
    let refused: Vec<&str> = events
        .iter()
        .filter_map(|e| match e {
            SessionEvent::ForceRefused { reason, .. } => Some(reason.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(
        refused,
        vec![
            "plan is not allowed now; allowed: identify, chat",
            "goodbye is not allowed now; allowed: chat, feedback"
        ]
    );
    let stages: Vec<Tool> = events
        .iter()
        .filter_map(|e| match e {
            SessionEvent::Turn { stage, .. } => Some(*stage),
            _ => None,
        })
        .collect();
    assert_eq!(
        stages,
        vec![Tool::Identify, Tool::Profile, Tool::Plan, Tool::ShowPose]
    );
    let has = |f: fn(&SessionEvent) -> bool| events.iter().any(f);
    assert!(has(
        |e| matches!(e, SessionEvent::Mark { note, .. } if note == "wobbly knee")
    ));
    assert!(has(|e| matches!(e, SessionEvent::PoseRepeat { .. })));
    assert!(has(|e| matches!(e, SessionEvent::PoseSkipped { .. })));
    assert!(has(|e| matches!(e, SessionEvent::Force { .. })));
    let starts = events
        .iter()
        .filter(|e| matches!(e, SessionEvent::PoseStart { .. }))
        .count();
    assert_eq!(starts, 2, "the repeat showed the pose again");
}

/// Stages decided by code, through the whole runner: a skip during a pose
/// ends it and shows the next one, a stop during a pose ends it and asks for
/// feedback, and the summary holds what the user said, under its field.
#[test]
fn code_stages_stop_and_skip_during_poses() {
    let tmp = home("code-stages");
    let script = Script::parse(
        Path::new("test.jsonl"),
        r#"
{"say": "Hi, I am Marco and I play football twice a week.", "expect": "identify"}
{"say": "Nice to meet you.", "expect": "profile"}
{"say": "No, never tried yoga.", "expect": "plan"}
{"say": "Ready!", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 4, "fps": 2, "errors": {"left_elbow": 60}, "seed": 1}}}
{"say": "Skip this one please.", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 4, "fps": 2, "errors": {"left_knee": 60}, "seed": 2}}}
{"say": "What is this pose good for?", "expect": "chat"}
{"frames": {"synth": {"seconds": 4, "fps": 2, "errors": {"left_knee": 60}, "seed": 3}}}
{"say": "I want to stop, my knee hurts.", "expect": "feedback"}
{"say": "It was nice but too short.", "expect": "goodbye"}
"#,
    )
    .unwrap();
    let manager = Manager::new(
        Box::new(FakeLlm::new(vec![json!(
            "It builds strength in your legs."
        )])),
        Prompts::embedded(),
        PoseLibrary::embedded(),
        Box::new(SummaryRecall::new(tmp.path())),
        ManagerConfig::default(),
    );
    let cfg = SessionConfig {
        memories: tmp.path().into(),
        trainer: TrainerConfig::default(),
        summary_attempts: 1,
        second_reader: false,
    };
    let mut events = Vec::new();
    let mut emit = |ev: &SessionEvent| events.push(ev.clone());
    let report = Runner::new(manager, cfg, &mut emit)
        .unwrap()
        .run(&script)
        .unwrap();
    assert_eq!(report.matched, report.annotated, "{events:#?}");
    let skipped = events
        .iter()
        .filter(|e| matches!(e, SessionEvent::PoseSkipped { .. }))
        .count();
    assert_eq!(skipped, 2, "the skip and the stop each end a pose");
    let chat = events.iter().find_map(|e| match e {
        SessionEvent::Turn {
            stage: tutor_engine::Tool::Chat,
            utterance,
            ..
        } => Some(utterance.clone()),
        _ => None,
    });
    assert!(
        chat.as_deref()
            .is_some_and(|c| c.starts_with("It builds strength")),
        "{chat:?}"
    );
    let summary =
        std::fs::read_to_string(Path::new(&report.session_dir).join("Summary.txt")).unwrap();
    assert!(
        summary.contains("Current sports: I play football twice a week"),
        "{summary}"
    );
    assert!(summary.contains("Yoga experience: never"), "{summary}");
    assert!(summary.contains("my knee hurts"), "{summary}");
    assert!(
        summary.contains("Feedback: It was nice, too short"),
        "{summary}"
    );
}
