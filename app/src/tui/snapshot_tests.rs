//! Whole screens as text snapshots: a recorded session's events (the fake
//! model's, from `data/fixtures/tui/events.jsonl`) fed to the view, drawn on
//! a `TestBackend`.

use super::draw;
use super::engine::ToUi;
use super::keys::Keymap;
use super::view::{Input, Limits, View};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use serde_json::Value;

fn events() -> Vec<Value> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/fixtures/tui/events.jsonl"
    );
    std::fs::read_to_string(path)
        .expect("the recorded events")
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON"))
        .collect()
}

/// A standing trainee with the left foot raised (COCO-17, pixels).
pub fn figure() -> Vec<[f64; 3]> {
    [
        (50.0, 10.0),
        (48.0, 8.0),
        (52.0, 8.0),
        (46.0, 9.0),
        (54.0, 9.0),
        (40.0, 25.0),
        (60.0, 25.0),
        (38.0, 8.0),
        (62.0, 8.0),
        (48.0, 0.0),
        (52.0, 0.0),
        (44.0, 60.0),
        (56.0, 60.0),
        (30.0, 72.0),
        (56.0, 80.0),
        (50.0, 82.0),
        (56.0, 100.0),
    ]
    .iter()
    .map(|(x, y)| [*x, *y, 0.9])
    .collect()
}

/// The view after the recorded session up to its `frames`-th frame.
pub fn view_at(frames: usize) -> View {
    let mut v = View::new(Limits {
        tolerance: 30.0,
        hold_s: 10.0,
        time_limit_s: 8.0,
    });
    let mut seen = 0;
    for (i, e) in events().into_iter().enumerate() {
        if e["event"] == "frame" {
            seen += 1;
            if seen > frames {
                break;
            }
        }
        if e["event"] == "thinking" {
            // The user's words reach the view before the turn.
            let line = e["line"].as_u64().unwrap_or(0) as usize;
            let script = include_str!("../../../data/fixtures/tui/session.jsonl");
            if let Some(text) = script
                .lines()
                .nth(line - 1)
                .and_then(|l| serde_json::from_str::<Value>(l).ok())
                .and_then(|l| l["say"].as_str().map(String::from))
            {
                v.apply(ToUi::User(text), i as f64 * 0.2);
            }
        }
        v.event(&e, i as f64 * 0.2);
        if e["event"] == "pose_start" {
            v.apply(ToUi::Keypoints(figure()), 0.0);
        }
    }
    v
}

fn screen(v: &View, w: u16, h: u16) -> TestBackend {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    let keys = Keymap::default();
    t.draw(|f| draw::render(v, &keys, f.area(), f.buffer_mut()))
        .unwrap();
    t.backend().clone()
}

#[test]
fn mid_pose_100x30() {
    let mut v = view_at(20);
    v.apply(ToUi::Keypoints(figure()), 5.0);
    insta::assert_snapshot!(screen(&v, 100, 30));
}

#[test]
fn streaming_paused_approving_100x30() {
    let mut v = view_at(1000);
    v.phase = super::view::Phase::Running;
    v.event(&serde_json::json!({"event": "thinking"}), 20.0);
    v.apply(ToUi::Piece("Goodbye Ada, see".into()), 20.0);
    v.paused = true;
    v.approve = true;
    v.pending = vec!["expression hap".into(), "rest".into()];
    insta::assert_snapshot!(screen(&v, 100, 30));
}

#[test]
fn ended_100x30() {
    let mut v = view_at(1000);
    v.apply(
        ToUi::Report(serde_json::json!({"session_dir": "memories/ada/SESSION"})),
        30.0,
    );
    insta::assert_snapshot!(screen(&v, 100, 30));
}

#[test]
fn smallest_80x24_lays_out() {
    let v = view_at(20);
    let s = screen(&v, 80, 24);
    insta::assert_snapshot!(s);
    let text = format!("{s}");
    for pane in [
        "Transcript",
        "Stages",
        "Status",
        "Pose: tree",
        "Working memory",
        "Memory of this user",
    ] {
        assert!(text.contains(pane), "{pane} is on the 80×24 screen");
    }
}

#[test]
fn too_small_says_so() {
    let v = view_at(20);
    let text = format!("{}", screen(&v, 79, 23));
    assert!(
        text.contains("needs at least 80×24; this terminal is 79×23"),
        "{text}"
    );
    assert!(!text.contains("Transcript"));
}

#[test]
fn overlays_100x30() {
    let mut v = view_at(20);
    v.help = true;
    insta::assert_snapshot!("help", screen(&v, 100, 30));
    v.help = false;
    v.input = Some(Input::Force);
    insta::assert_snapshot!("force", screen(&v, 100, 30));
    v.input = Some(Input::Say("I need a break".into()));
    let text = format!("{}", screen(&v, 100, 30));
    assert!(
        text.contains("say (as the user) ▸ I need a break▌"),
        "{text}"
    );
}
