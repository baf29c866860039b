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
    let mut face = match &view.face {
        Some((n, true)) => format!("{n} (known)"),
        Some((n, false)) => format!("{n} (new)"),
        None => "-".into(),
    };
    if let Some(seen) = &view.seen {
        face = format!("{face} · sees {seen}");
    }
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
    let t = &view.last_turn;
    let ms = |v: Option<f64>| v.map(|v| format!("{v:.0}")).unwrap_or_else(|| "-".into());
    let mut turn = match t.total_ms() {
        None => "-".to_string(),
        Some(total) => {
            let ear = match (t.ear_ms, t.final_pass_ms) {
                (None, _) => "typed".to_string(),
                (Some(e), Some(p)) => format!("ear {e:.0} (pass {p:.0})"),
                (Some(e), None) => format!("ear {e:.0}"),
            };
            // The total first: a narrow pane cuts the details, not it.
            format!(
                "{total:.0} ms = {ear} + reply {} + voice {}",
                ms(t.reply_ms),
                ms(t.voice_ms)
            )
        }
    };
    turn = cut(&turn, w.saturating_sub(8));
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
        row("turn", vec![Span::raw(turn)]),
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
    use crate::tui::panes::testing;
    use crate::tui::panes::testing::rows;
    use crate::tui::view::Limits;
    use tutor_engine::robot::{LinkState, RobotReport};
    use tutor_engine::session::event::{FaceSeen, RobotInfo};
    use tutor_engine::voice::SpeechEvent;
    use tutor_engine::{SessionEvent, ToolCall};

    #[test]
    fn latency_tokens_link_and_voice() {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        v.event(&testing::session_start("smollm2", 2), 0.0);
        let robot = RobotInfo {
            kind: "sim".into(),
            at: "simulator".into(),
            link: LinkState::Connected,
        };
        let body = SessionEvent::Body {
            robot: Some(robot),
            voice: Some("piper".into()),
            robot_speaks: false,
        };
        v.event(&body, 0.0);
        for (l, p) in [(400.0, 900), (800.0, 950), (1600.0, 1000)] {
            if l > 1000.0 {
                let heard = SessionEvent::Heard {
                    line: 3,
                    text: "x".into(),
                    segments: vec![],
                    audio_s: 1.0,
                    elapsed_s: 0.8,
                    end_to_final_s: Some(0.72),
                    final_s: Some(0.05),
                };
                v.event(&heard, 0.0);
                let thinking = SessionEvent::Thinking {
                    line: 3,
                    stage: None,
                    t: None,
                };
                v.event(&thinking, 0.0);
            }
            let mut turn = testing::turn(ToolCall::Chat, "x");
            if let SessionEvent::Turn {
                latency_ms,
                prompt_tokens,
                ..
            } = &mut turn
            {
                (*latency_ms, *prompt_tokens) = (l, p);
            }
            v.event(&turn, 0.0);
        }
        let link = LinkState::Retrying {
            error: "refused".into(),
            attempt: 3,
            retry_in_ms: 1000,
        };
        v.event(&SessionEvent::robot(RobotReport::Link { link }, 0.0), 0.0);
        let speech = SpeechEvent::Started {
            utterance: 1,
            first_audio_ms: 170.0,
        };
        v.event(&SessionEvent::Speech { speech }, 0.0);
        let seen = FaceSeen::Named {
            name: Some("Ada".into()),
            known: true,
            recalled: None,
        };
        v.event(&SessionEvent::Face { line: 0, seen }, 0.0);
        v.event(&SessionEvent::Listening { line: 0 }, 0.0);
        v.event(&SessionEvent::MicLevel { dbfs: -24.0 }, 0.0);
        let mut buf = Buffer::empty(Rect::new(0, 0, 70, 9));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[1].contains("smollm2 · 2 threads · en"), "{r:#?}");
        assert!(r[2].contains("▂▄█ 1600 ms"), "{r:#?}");
        assert!(
            r[3].contains("2490 ms = ear 720 (pass 50) + reply 1600 + voice 170"),
            "{r:#?}"
        );
        assert!(r[4].contains("1000 tok"), "{r:#?}");
        assert!(r[5].contains("mic listening ▮▮▮▯▯ -24 dB"), "{r:#?}");
        assert!(r[6].contains("Ada (known) · voice speaking"), "{r:#?}");
        assert!(
            r[7].contains("sim simulator retrying (try 3, 1000 ms): refused"),
            "{r:#?}"
        );
        assert_eq!(buf[(9, 7)].fg, Color::Red, "a lost link is red");
    }
}
