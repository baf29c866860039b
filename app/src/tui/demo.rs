//! A recorded session's view: the fake model's session from
//! `data/fixtures/tui/events.jsonl` (recorded with `tutor session`) fed to a
//! [`View`]. The snapshot tests draw it; `tutor bench tui` times drawing it.

use super::view::{Limits, View};
use super::worker::ToUi;
use serde_json::Value;
use tutor_engine::SessionEvent;

const EVENTS: &str = include_str!("../../../data/fixtures/tui/events.jsonl");
const SCRIPT: &str = include_str!("../../../data/fixtures/tui/session.jsonl");

fn events() -> Vec<SessionEvent> {
    EVENTS
        .lines()
        .map(|l| serde_json::from_str(l).expect("the recorded events are session events"))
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
        if let SessionEvent::Frame { .. } = e {
            seen += 1;
            if seen > frames {
                break;
            }
        }
        if let SessionEvent::Thinking { line, .. } = e {
            // The user's words reach the view before the turn.
            if let Some(text) = SCRIPT
                .lines()
                .nth(line.saturating_sub(1))
                .and_then(|l| serde_json::from_str::<Value>(l).ok())
                .and_then(|l| l["say"].as_str().map(String::from))
            {
                v.apply(ToUi::User(text), i as f64 * 0.2);
            }
        }
        v.event(&e, i as f64 * 0.2);
        if let SessionEvent::PoseStart { .. } = e {
            v.apply(ToUi::Keypoints(figure()), 0.0);
        }
    }
    v
}
