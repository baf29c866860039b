//! The conversation as it happens: the user's words, the tutor's (streaming
//! while the LLM writes), and the stage changes and tool calls between them.

use super::{block, wrap};
use crate::tui::view::{View, Who};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

pub fn render(view: &View, area: Rect, buf: &mut Buffer) {
    let title = if view.scroll > 0 {
        format!(" Transcript (↑{}) ", view.scroll)
    } else {
        " Transcript ".to_string()
    };
    let b = block(&title);
    let inner = b.inner(area);
    b.render(area, buf);
    let width = inner.width as usize;
    let h = inner.height as usize;
    // Only the entries that reach the screen are wrapped: newest first,
    // until the pane (and the scroll-back) is full.
    let need = h + view.scroll;
    let mut newest_first: Vec<Vec<Line>> = Vec::new();
    let mut count = 0;
    if let Some(s) = &view.streaming {
        // The reply streams as the model writes it, closing quote and all.
        let s = s.trim_end_matches('"');
        let l = entry(Who::Tutor, if s.is_empty() { "…" } else { s }, true, width);
        count += l.len();
        newest_first.push(l);
    }
    for e in view.transcript.iter().rev() {
        if count >= need {
            break;
        }
        let l = entry(e.who, &e.text, false, width);
        count += l.len();
        newest_first.push(l);
    }
    let lines: Vec<Line> = newest_first.into_iter().rev().flatten().collect();
    let end = lines
        .len()
        .saturating_sub(view.scroll.min(lines.len().saturating_sub(h)));
    let start = end.saturating_sub(h);
    Paragraph::new(lines[start..end].to_vec()).render(inner, buf);
}

/// One transcript entry, wrapped, with its speaker.
fn entry(who: Who, text: &str, live: bool, width: usize) -> Vec<Line<'static>> {
    let (label, style) = match who {
        Who::User => ("you   ", Style::default().fg(Color::Cyan)),
        Who::Tutor => ("tutor ", Style::default().fg(Color::Green)),
        Who::Stage => ("", Style::default().fg(Color::Yellow)),
        Who::Note => (
            "",
            Style::default()
                .fg(Color::DarkGray)
                .add_modifier(Modifier::ITALIC),
        ),
    };
    let indent = label.chars().count();
    let body = if live {
        format!("{text}▌")
    } else {
        text.to_string()
    };
    let text_style = if who == Who::Tutor {
        Style::default()
    } else {
        style
    };
    wrap(&body, width.saturating_sub(indent))
        .into_iter()
        .enumerate()
        .map(|(i, l)| {
            let head = if i == 0 {
                label.to_string()
            } else {
                " ".repeat(indent)
            };
            Line::from(vec![
                Span::styled(head, style.add_modifier(Modifier::BOLD)),
                Span::styled(l, text_style),
            ])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::panes::testing::{self, rows};
    use crate::tui::view::{Limits, View};
    use crate::tui::worker::ToUi;
    use tutor_engine::ToolCall;

    fn view() -> View {
        View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        })
    }

    #[test]
    fn streams_then_marks_the_stage() {
        let mut v = view();
        v.apply(ToUi::User("Hello, I am Ada.".into()), 0.0);
        v.event(&testing::thinking(), 0.0);
        v.apply(ToUi::Piece("Hello Ada,".into()), 0.0);
        let mut buf = Buffer::empty(Rect::new(0, 0, 40, 6));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[1].contains("you   Hello, I am Ada."), "{r:#?}");
        assert!(r[2].contains("tutor Hello Ada,▌"), "{r:#?}");
        let call = ToolCall::Identify { name: "Ada".into() };
        v.event(&testing::turn(call, "Hello Ada, nice to meet you."), 0.0);
        let mut buf = Buffer::empty(Rect::new(0, 0, 40, 6));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[2].contains("→ identify(name=Ada)"), "{r:#?}");
        assert!(
            r[3].contains("tutor Hello Ada, nice to meet you."),
            "{r:#?}"
        );
        assert!(
            !r.iter().any(|l| l.contains('▌')),
            "no longer streaming: {r:#?}"
        );
    }

    #[test]
    fn shows_the_end_and_scrolls_back() {
        let mut v = view();
        for i in 0..20 {
            v.apply(ToUi::User(format!("line {i}")), 0.0);
        }
        let mut buf = Buffer::empty(Rect::new(0, 0, 30, 5));
        render(&v, buf.area, &mut buf);
        assert!(rows(&buf)[3].contains("line 19"));
        v.scroll = 5;
        let mut buf = Buffer::empty(Rect::new(0, 0, 30, 5));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[3].contains("line 14"), "{r:#?}");
        assert!(r[0].contains("↑5"), "{r:#?}");
    }
}
