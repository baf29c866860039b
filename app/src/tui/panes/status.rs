//! The machine's side: the model, how fast turns are, how big prompts are,
//! the senses, the robot's link and the voice.

use super::{block, cut, sparkline};
use crate::tui::view::View;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

/// A five-step meter from -60 to 0 dBFS, and the figure.
fn level(dbfs: Option<f64>) -> String {
    let Some(db) = dbfs else { return String::new() };
    let steps = (((db + 60.0) / 12.0).clamp(0.0, 5.0)).round() as usize;
    format!(" {}{} {db:.0} dB", "▮".repeat(steps), "▯".repeat(5 - steps))
}

pub fn render(view: &View, area: Rect, buf: &mut Buffer) {
    let b = block(" Status ");
    let inner = b.inner(area);
    b.render(area, buf);
    let w = inner.width as usize;
    let key = Style::default().fg(Color::DarkGray);
    let row = |k: &str, spans: Vec<Span<'static>>| {
        let mut v = vec![Span::styled(format!("{k:<8}"), key)];
        v.extend(spans);
        Line::from(v)
    };
    let spark = w.saturating_sub(8 + 10).clamp(4, 40);
    let model = if view.model.is_empty() {
        "loading…".to_string()
    } else {
        format!("{} · {} threads · {}", view.model, view.threads, view.lang)
    };
    let last = |v: &[u64], unit: &str| {
        v.last()
            .map(|l| format!(" {l} {unit}"))
            .unwrap_or_else(|| " -".into())
    };
    let good = Style::default().fg(Color::Green);
    let bad = Style::default().fg(Color::Red).add_modifier(Modifier::BOLD);
    let link = match (&view.robot, &view.link) {
        (None, _) => Span::styled("none", key),
        (Some(r), l) => {
            let l = l.clone().unwrap_or_default();
            let style = if l == "connected" {
                good
            } else if l.starts_with("retrying") {
                bad
            } else {
                Style::default()
            };
            Span::styled(
                cut(
                    &format!("{r} {l} · {} done", view.robot_done),
                    w.saturating_sub(8),
                ),
                style,
            )
        }
    };
    let face = match &view.face {
        Some((n, true)) => format!("{n} (known)"),
        Some((n, false)) => format!("{n} (new)"),
        None => "-".into(),
    };
    let voice = match (&view.voice, view.speaking) {
        (None, _) => Span::styled("off", key),
        (Some(_), true) => Span::styled("speaking", good.add_modifier(Modifier::BOLD)),
        (Some(_), false) => Span::raw("quiet"),
    };
    let camera = if view.fps > 0.0 {
        format!("{:.1} fps", view.fps)
    } else {
        "-".into()
    };
    let lines = vec![
        row("model", vec![Span::raw(cut(&model, w.saturating_sub(8)))]),
        row(
            "latency",
            vec![
                Span::styled(
                    sparkline(&view.latency_ms, spark),
                    Style::default().fg(Color::Yellow),
                ),
                Span::raw(last(&view.latency_ms, "ms")),
            ],
        ),
        row(
            "prompt",
            vec![
                Span::styled(
                    sparkline(&view.prompt_tokens, spark),
                    Style::default().fg(Color::Blue),
                ),
                Span::raw(last(&view.prompt_tokens, "tok")),
            ],
        ),
        row(
            "senses",
            vec![Span::raw(cut(
                &format!(
                    "mic {}{} · camera {camera}",
                    view.mic,
                    level(view.mic_level)
                ),
                w.saturating_sub(8),
            ))],
        ),
        row(
            "face",
            vec![Span::raw(face), Span::styled(" · voice ", key), voice],
        ),
        row("robot", vec![link]),
    ];
    Paragraph::new(lines).render(inner, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::panes::testing::rows;
    use crate::tui::view::Limits;
    use serde_json::json;

    #[test]
    fn latency_tokens_link_and_voice() {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        v.event(&json!({"event": "session_start", "model": "smollm2", "threads": 2, "lang": "en", "script": "s"}), 0.0);
        v.event(&json!({"event": "body", "robot": {"kind": "sim", "at": "simulator"}, "voice": "piper"}), 0.0);
        for (l, p) in [(400.0, 900), (800.0, 950), (1600.0, 1000)] {
            v.event(&json!({"event": "turn", "stage": "chat", "tool": {"tool": "chat"}, "utterance": "x",
                "latency_ms": l, "prompt_tokens": p}), 0.0);
        }
        v.event(&json!({"event": "robot_link", "link": {"state": "retrying", "error": "refused", "attempt": 3, "retry_in_ms": 1000}}), 0.0);
        v.event(&json!({"event": "speech", "speech": "started", "utterance": 1, "first_audio_ms": 170.0}), 0.0);
        v.event(&json!({"event": "face", "name": "Ada", "known": true}), 0.0);
        v.event(&json!({"event": "listening"}), 0.0);
        v.event(&json!({"event": "mic_level", "dbfs": -24.0}), 0.0);
        let mut buf = Buffer::empty(Rect::new(0, 0, 60, 8));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[1].contains("smollm2 · 2 threads · en"), "{r:#?}");
        assert!(r[2].contains("▂▄█ 1600 ms"), "{r:#?}");
        assert!(r[3].contains("1000 tok"), "{r:#?}");
        assert!(r[4].contains("mic listening ▮▮▮▯▯ -24 dB"), "{r:#?}");
        assert!(r[5].contains("Ada (known) · voice speaking"), "{r:#?}");
        assert!(
            r[6].contains("sim simulator retrying (try 3, 1000 ms): refused"),
            "{r:#?}"
        );
        assert_eq!(buf[(9, 6)].fg, Color::Red, "a lost link is red");
    }
}
