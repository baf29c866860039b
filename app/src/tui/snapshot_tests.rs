//! Whole screens as text snapshots: the recorded session's view
//! ([`super::demo`]) drawn on a `TestBackend` at 100×30 and 80×24.

use super::demo::{figure, view_at};
use super::draw;
use super::keys::Keymap;
use super::view::{Input, View};
use super::worker::ToUi;
use ratatui::backend::TestBackend;
use ratatui::Terminal;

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
    v.event(
        &tutor_engine::SessionEvent::Thinking {
            line: 0,
            stage: None,
            t: None,
        },
        20.0,
    );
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

/// A memory question being typed, then its answer and a failed one: both in
/// the transcript, marked as the memory's, and on the timeline.
#[test]
fn a_memory_answer_shows_in_the_transcript() {
    use super::asker::Answered;
    let mut v = view_at(20);
    v.input = Some(Input::Ask("who is advanced?".into()));
    let text = format!("{}", screen(&v, 100, 30));
    assert!(text.contains("ask memory ▸ who is advanced?▌"), "{text}");
    v.input = None;
    v.apply(
        ToUi::Answered(Answered {
            question: "who is advanced?".into(),
            answer: Ok("2 people: Ada, Bo.".into()),
            method: "graph-query",
            ms: 120.0,
        }),
        6.0,
    );
    v.apply(
        ToUi::Answered(Answered {
            question: "whose dog?".into(),
            answer: Err("the code does not understand".into()),
            method: "graph-query",
            ms: 3.0,
        }),
        7.0,
    );
    let text = format!("{}", screen(&v, 100, 30));
    assert!(
        text.contains("memory (graph-query, 0.1 s): who is advanced?"),
        "{text}"
    );
    // The pane wraps the answer after "→ 2".
    assert!(
        text.contains("who is advanced? → 2") && text.contains("people: Ada, Bo."),
        "{text}"
    );
    assert!(text.contains("whose dog? → no answer"), "{text}");
    assert!(
        text.contains("asked: who is advanced?"),
        "the timeline: {text}"
    );
}

/// Who the camera sees, and how sure, in the status pane; someone else who
/// steps in is a note and a moment on the timeline.
#[test]
fn the_status_pane_shows_who_the_camera_sees() {
    use tutor_engine::perception::watch::Who;
    use tutor_engine::SessionEvent;
    let mut v = view_at(20);
    v.apply(
        ToUi::Event(SessionEvent::Seen {
            t: 4.0,
            who: Some(Who::Known("Ada".into())),
            votes: 4,
            of: 5,
            distance: Some(0.412),
            ms: 61.0,
        }),
        4.0,
    );
    let text = format!("{}", screen(&v, 100, 30));
    assert!(text.contains("sees Ada 0.41 4/5"), "{text}");
    v.apply(
        ToUi::Event(SessionEvent::FaceChanged {
            t: 5.0,
            from: "Ada".into(),
            to: Who::Stranger(1),
        }),
        5.0,
    );
    let text = format!("{}", screen(&v, 140, 40));
    assert!(
        text.contains("someone else in front of the robot: stranger 1"),
        "{text}"
    );
}
