//! The session's stages in order, with the tool calls, the refused
//! transitions, the poses and what the operator did.

use super::{block, cut};
use crate::tui::view::{Kind, View};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

pub fn render(view: &View, area: Rect, buf: &mut Buffer) {
    let b = block(" Stages ");
    let inner = b.inner(area);
    b.render(area, buf);
    let w = inner.width as usize;
    let h = inner.height as usize;
    let start = view.timeline.len().saturating_sub(h);
    let lines: Vec<Line> = view.timeline[start..]
        .iter()
        .map(|m| {
            let (mark, style) = match m.kind {
                Kind::Stage => ("●", Style::default().fg(Color::Yellow)),
                Kind::Refused => ("✗", Style::default().fg(Color::Red)),
                Kind::Pose => ("◆", Style::default().fg(Color::Magenta)),
                Kind::Operator => (
                    "»",
                    Style::default()
                        .fg(Color::Cyan)
                        .add_modifier(Modifier::BOLD),
                ),
                Kind::Robot => ("!", Style::default().fg(Color::LightRed)),
                Kind::Sense => ("~", Style::default().fg(Color::LightRed)),
                Kind::Memory => ("◎", Style::default().fg(Color::Blue)),
            };
            Line::from(vec![
                Span::styled(
                    format!("{:>6.1}s ", m.clock),
                    Style::default().fg(Color::DarkGray),
                ),
                Span::styled(format!("{mark} "), style),
                Span::styled(cut(&m.text, w.saturating_sub(10)), style),
            ])
        })
        .collect();
    Paragraph::new(lines).render(inner, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::panes::testing::{self, rows};
    use crate::tui::view::Limits;
    use tutor_engine::{SessionEvent, Tool, ToolCall};

    #[test]
    fn refusals_and_operator_moves_are_marked() {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        let mut turn = testing::turn(ToolCall::Chat, "hi");
        if let SessionEvent::Turn { refusals, .. } = &mut turn {
            *refusals = vec!["plan is not allowed now; allowed: identify, chat".into()];
        }
        v.event(&turn, 0.0);
        let refused = SessionEvent::ForceRefused {
            tool: Tool::Goodbye,
            reason: "goodbye is not allowed now; allowed: identify, chat".into(),
        };
        v.event(&refused, 0.0);
        let mark = SessionEvent::Mark {
            clock: 12.5,
            unix_s: 0.0,
            note: "she laughed".into(),
            stage: None,
            pose: None,
        };
        v.event(&mark, 0.0);
        let mut buf = Buffer::empty(Rect::new(0, 0, 60, 6));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[1].contains("✗ plan is not allowed now"), "{r:#?}");
        assert!(r[2].contains("● chat"), "{r:#?}");
        assert!(
            r[3].contains("✗ force goodbye refused: goodbye is not allowed"),
            "{r:#?}"
        );
        assert!(r[4].contains("12.5s » mark she laughed"), "{r:#?}");
    }
}
