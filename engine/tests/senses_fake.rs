//! The senses in a session, on FAKE perception (scripted transcripts, poses
//! and faces): WAV turns, frames through the tracker into the trainer, and a
//! face that is enrolled at the end and recognised next time.

use serde_json::{json, Value};
use std::path::Path;
use tutor_engine::agent::prompts::Prompts;
use tutor_engine::agent::{Manager, ManagerConfig};
use tutor_engine::memory::recall::SummaryRecall;
use tutor_engine::perception::faces::FaceDb;
use tutor_engine::perception::{BBox, FaceObservation, FaceQuality, Person, Senses};
use tutor_engine::session::event::FaceSeen;
use tutor_engine::session::script::Script;
use tutor_engine::session::{Runner, SessionConfig, SessionEvent, SessionReport};
use tutor_engine::testing::FakeLlm;
use tutor_engine::testing::{FakeFaces, FakeFrames, FakePose, FakeSpeech, Scratch};
use tutor_engine::trainer::{synth, PoseLibrary, TrainerConfig};

fn dir(name: &str) -> Scratch {
    Scratch::new(&format!("senses-{name}"))
}

fn run(
    dir: &Path,
    script: &str,
    replies: Vec<Value>,
    senses: Senses,
) -> (SessionReport, Vec<SessionEvent>) {
    let path = dir.join("s.jsonl");
    let script = Script::parse(&path, script).unwrap();
    let memories = dir.join("memories");
    let manager = Manager::new(
        Box::new(FakeLlm::new(replies)),
        Prompts::embedded(),
        PoseLibrary::embedded(),
        Box::new(SummaryRecall::new(&memories)),
        ManagerConfig {
            stages: tutor_engine::agent::StageDecider::Model,
            ..Default::default()
        },
    );
    let mut events = Vec::new();
    let mut emit = |ev: &SessionEvent| events.push(ev.clone());
    let cfg = SessionConfig {
        memories,
        trainer: TrainerConfig::default(),
        summary_attempts: 1,
        second_reader: false,
    };
    let report = Runner::new(manager, cfg, &mut emit)
        .unwrap()
        .with_senses(senses)
        .run(&script)
        .unwrap();
    (report, events)
}

fn summary() -> Value {
    json!({"hobbies": "none", "current_sports": "none", "past_sports": "none", "yoga_experience": "never",
           "difficulties": "none", "feedback": "none", "other": "none"})
}

fn face(e0: f32, size: f64) -> FaceObservation {
    let mut embedding = vec![0.0; 128];
    embedding[0] = e0;
    FaceObservation {
        bbox: BBox {
            x0: 0.0,
            y0: 0.0,
            x1: size,
            y1: size,
        },
        score: 0.95,
        embedding,
        quality: FaceQuality {
            size_px: size,
            sharpness: 200.0,
            frontal: 0.9,
        },
    }
}

#[test]
fn wav_turns_become_user_turns_and_an_empty_one_is_not_a_turn() {
    let d = dir("hear");
    std::fs::write(d.join("a.wav"), b"x").unwrap();
    std::fs::write(d.join("b.wav"), b"x").unwrap();
    let senses = Senses {
        ears: Some(Box::new(FakeSpeech::new(["Hi, I am Marco.", ""]))),
        ..Default::default()
    };
    let (report, events) = run(
        &d,
        "{\"hear\": \"a.wav\", \"expect\": \"identify\"}\n{\"hear\": \"b.wav\"}\n",
        vec![
            json!({"tool": "identify", "name": "Marco", "say": "Hi Marco!"}),
            summary(),
        ],
        senses,
    );
    assert_eq!(report.turns, 1);
    assert_eq!(report.matched, 1);
    let heard = events
        .iter()
        .position(|e| matches!(e, SessionEvent::Heard { .. }))
        .unwrap();
    assert!(
        events[..heard]
            .iter()
            .any(|e| matches!(e, SessionEvent::Listening { .. })),
        "listening is shown before the transcript: {events:?}"
    );
    assert!(
        events
            .iter()
            .any(|e| matches!(e, SessionEvent::NotHeard { .. })),
        "{events:?}"
    );
    // A missing WAV names the script line.
    let senses = Senses {
        ears: Some(Box::new(FakeSpeech::new(["x"]))),
        ..Default::default()
    };
    let script = Script::parse(&d.join("s.jsonl"), "{\"hear\": \"missing.wav\"}\n").unwrap();
    let manager = Manager::new(
        Box::new(FakeLlm::new(vec![])),
        Prompts::embedded(),
        PoseLibrary::embedded(),
        Box::new(SummaryRecall::new(&d.join("m2"))),
        ManagerConfig {
            stages: tutor_engine::agent::StageDecider::Model,
            ..Default::default()
        },
    );
    let mut emit = |_: &SessionEvent| {};
    let cfg = SessionConfig {
        memories: d.join("m2"),
        trainer: TrainerConfig::default(),
        summary_attempts: 1,
        second_reader: false,
    };
    let e = Runner::new(manager, cfg, &mut emit)
        .unwrap()
        .with_senses(senses)
        .run(&script)
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.jsonl:1") && e.contains("missing.wav"), "{e}");
}

#[test]
fn frames_through_the_pose_model_follow_the_trainee_and_score_the_pose() {
    let d = dir("see");
    let lib = PoseLibrary::embedded();
    let mountain = lib.get("mountain").unwrap();
    let spec: synth::SynthSpec =
        serde_json::from_value(json!({"seconds": 14, "fps": 2, "seed": 4})).unwrap();
    let frames = synth::frames(mountain, &spec, 0.0).unwrap();
    // The trainee, with a passer-by who is bigger but far off, in every frame.
    let people: Vec<Vec<Person>> = frames
        .iter()
        .map(|f| {
            let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for k in &f.keypoints {
                x0 = x0.min(k.x);
                y0 = y0.min(k.y);
                x1 = x1.max(k.x);
                y1 = y1.max(k.y);
            }
            let trainee = Person {
                keypoints: f.keypoints,
                score: 0.8,
                bbox: BBox { x0, y0, x1, y1 },
            };
            let mut other = trainee.clone();
            for k in other.keypoints.iter_mut() {
                k.x = k.x * 0.1 + 5000.0;
            }
            other.bbox = BBox {
                x0: 4000.0,
                y0: 0.0,
                x1: 9000.0,
                y1: 9000.0,
            };
            if f.t == 0.0 {
                vec![trainee]
            } else {
                vec![other, trainee]
            }
        })
        .collect();
    let senses = Senses {
        pose: Some(Box::new(FakePose::new(people))),
        frames: Some(Box::new(FakeFrames {
            count: frames.len(),
            fps: 2.0,
        })),
        ..Default::default()
    };
    let (report, events) = run(
        &d,
        "{\"say\": \"I am Ada\"}\n{\"say\": \"swim\"}\n{\"say\": \"go\"}\n{\"say\": \"ready\"}\n{\"frames\": {\"video\": \"clip.mp4\"}}\n",
        vec![
            json!({"tool": "identify", "name": "Ada", "say": "Hi Ada"}),
            json!({"tool": "profile", "say": "Sports?"}),
            json!({"tool": "plan", "level": 1, "say": "Level one"}),
            json!({"tool": "show_pose", "pose": "mountain", "say": "Mountain"}),
            summary(),
        ],
        senses,
    );
    assert_eq!(report.poses.len(), 1, "{events:?}");
    assert!(report.poses[0].success, "{:?}", report.poses);
    let Some(SessionEvent::Vision {
        trainee_missing,
        most_people,
        fps,
        ..
    }) = events
        .iter()
        .find(|e| matches!(e, SessionEvent::Vision { .. }))
    else {
        panic!("no vision event: {events:?}");
    };
    assert_eq!(*trainee_missing, 0);
    assert_eq!(*most_people, 2);
    assert!(*fps > 0.0);
}

#[test]
fn an_unknown_face_is_enrolled_at_the_end_and_known_next_time() {
    let d = dir("face");
    std::fs::write(d.join("me.jpg"), b"x").unwrap();
    let faces_dir = d.join("faces");
    let senses = |obs: Vec<Vec<FaceObservation>>| Senses {
        faces: Some(Box::new(FakeFaces::new(obs))),
        frames: Some(Box::new(FakeFrames { count: 1, fps: 1.0 })),
        face_db: Some(FaceDb::open(&faces_dir, "fake").unwrap()),
        ..Default::default()
    };
    // The first image is too small to enrol from; the second is good.
    let script = "{\"face\": {\"image\": \"me.jpg\"}}\n{\"face\": {\"image\": \"me.jpg\"}}\n{\"say\": \"I am Marco\"}\n";
    let (_, events) = run(
        &d,
        script,
        vec![
            json!({"tool": "identify", "name": "Marco", "say": "Hi Marco"}),
            summary(),
        ],
        senses(vec![vec![face(1.0, 20.0)], vec![face(1.0, 150.0)]]),
    );
    let first = events
        .iter()
        .find(|e| matches!(e, SessionEvent::Face { .. }))
        .unwrap();
    let SessionEvent::Face {
        seen: FaceSeen::Stranger { enrol_gate, .. },
        ..
    } = first
    else {
        panic!("not a stranger: {first}");
    };
    assert!(
        enrol_gate.as_deref().unwrap().contains("too small"),
        "{first}"
    );
    let Some(SessionEvent::FaceEnrolled {
        name, embeddings, ..
    }) = events
        .iter()
        .find(|e| matches!(e, SessionEvent::FaceEnrolled { .. }))
    else {
        panic!("{events:?}");
    };
    assert_eq!(name, "Marco");
    assert_eq!(*embeddings, 1);
    // Next session: the face is Marco's, with the distance.
    let (report, events) = run(
        &d,
        "{\"face\": {\"image\": \"me.jpg\"}}\n",
        vec![summary()],
        senses(vec![vec![face(1.05, 140.0)]]),
    );
    let f = events
        .iter()
        .find(|e| matches!(e, SessionEvent::Face { .. }))
        .unwrap();
    let SessionEvent::Face {
        seen: FaceSeen::Known { name, distance, .. },
        ..
    } = f
    else {
        panic!("not known: {f}");
    };
    assert_eq!(name, "Marco", "{f}");
    assert!(*distance < 0.1);
    assert!(!events
        .iter()
        .any(|e| matches!(e, SessionEvent::FaceEnrolled { .. })));
    assert!(
        report.session_dir.contains("marco") || report.session_dir.contains("Marco"),
        "{}",
        report.session_dir
    );
}

/// A stream watched for faces: the first person who stays is the user
/// (one odd frame changes nothing), someone who steps in later and stays
/// is reported, and only the user's own frames are enrolled.
#[test]
fn a_face_stream_settles_on_the_user_and_reports_whoever_steps_in() {
    let d = dir("face-stream");
    let faces_dir = d.join("faces");
    let a = || vec![face(1.0, 150.0)];
    let b = || vec![face(-1.0, 150.0)];
    let looks = vec![vec![], a(), a(), a(), b(), a(), a(), b(), b(), b()];
    let senses = Senses {
        faces: Some(Box::new(FakeFaces::new(looks))),
        frames: Some(Box::new(FakeFrames {
            count: 10,
            fps: 5.0,
        })),
        face_db: Some(FaceDb::open(&faces_dir, "fake").unwrap()),
        ..Default::default()
    };
    let (_, events) = run(
        &d,
        "{\"face\": {\"video\": \"corridor.mp4\"}}\n{\"say\": \"I am Marco\"}\n",
        vec![
            json!({"tool": "identify", "name": "Marco", "say": "Hi Marco"}),
            summary(),
        ],
        senses,
    );
    let seen: Vec<String> = events
        .iter()
        .filter_map(|e| match e {
            SessionEvent::Seen { who, votes, .. } => {
                Some(format!("{} {votes}", who.as_ref().unwrap()))
            }
            _ => None,
        })
        .collect();
    assert_eq!(seen, ["stranger 1 3", "stranger 2 3"], "{events:?}");
    assert!(
        events
            .iter()
            .any(|e| matches!(e, SessionEvent::FaceChanged { from, .. } if from == "stranger 1")),
        "{events:?}"
    );
    let Some(SessionEvent::FaceStream {
        frames,
        looks,
        seen,
        ..
    }) = events
        .iter()
        .find(|e| matches!(e, SessionEvent::FaceStream { .. }))
    else {
        panic!("{events:?}");
    };
    assert_eq!((*frames, *looks), (10, 10));
    assert_eq!(seen.as_deref(), Some("stranger 2"));
    let Some(SessionEvent::FaceEnrolled {
        name, candidates, ..
    }) = events
        .iter()
        .find(|e| matches!(e, SessionEvent::FaceEnrolled { .. }))
    else {
        panic!("{events:?}");
    };
    // The five looks at the user, none of the newcomer's four.
    assert_eq!((name.as_str(), *candidates), ("Marco", 5));
}
