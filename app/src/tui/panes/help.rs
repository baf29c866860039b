//! Overlays: the keys, and the stage picker for forcing a stage.

use super::block;
use crate::tui::keys::{Action, Keymap};
use crate::tui::view::View;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph, Widget};
use tutor_engine::Tool;

fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    }
}

/// A bordered box of `lines`, `w` wide, over the middle of `area`.
fn overlay(title: &str, lines: Vec<Line>, w: u16, area: Rect, buf: &mut Buffer) {
    let r = centered(area, w, lines.len() as u16 + 2);
    Clear.render(r, buf);
    let b = block(title);
    let inner = b.inner(r);
    b.render(r, buf);
    Paragraph::new(lines).render(inner, buf);
}

pub fn render_help(keys: &Keymap, area: Rect, buf: &mut Buffer) {
    let lines: Vec<Line> = Action::ALL
        .iter()
        .map(|a| {
            Line::from(vec![
                Span::styled(
                    format!(" {:>6}  ", keys.label(*a)),
                    Style::default()
                        .fg(Color::Cyan)
                        .add_modifier(Modifier::BOLD),
                ),
                Span::raw(a.describe()),
            ])
        })
        .chain([
            Line::raw(""),
            Line::styled(
                " Keys are set in a TOML file: --keys FILE (see README)",
                Style::default().fg(Color::DarkGray),
            ),
        ])
        .collect();
    overlay(" Keys (any key closes) ", lines, 60, area, buf);
}

/// The stage picker: a digit forces that stage; those the rules allow now
/// are bright, the rest dim (forcing them shows the refusal).
pub fn render_force(view: &View, area: Rect, buf: &mut Buffer) {
    let lines: Vec<Line> = Tool::ALL
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let legal = view.legal.iter().any(|l| l == t.name());
            let style = if legal {
                Style::default().add_modifier(Modifier::BOLD)
            } else {
                Style::default().fg(Color::DarkGray)
            };
            Line::from(vec![
                Span::styled(format!(" {}  ", i + 1), Style::default().fg(Color::Cyan)),
                Span::styled(format!("{:<10}", t.name()), style),
                Span::styled(
                    if legal { "allowed now" } else { "" },
                    Style::default().fg(Color::Green),
                ),
            ])
        })
        .collect();
    overlay(" Force a stage (Esc cancels) ", lines, 40, area, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::panes::testing::text;
    use crate::tui::view::Limits;

    #[test]
    fn help_lists_every_key() {
        let keys = Keymap::parse("pause = \"space\"").unwrap();
        let mut buf = Buffer::empty(Rect::new(0, 0, 80, 24));
        render_help(&keys, buf.area, &mut buf);
        let t = text(&buf);
        for a in Action::ALL {
            assert!(t.contains(a.describe()), "{} missing:\n{t}", a.name());
        }
        assert!(t.contains("space  pause / resume the agent"), "{t}");
    }

    #[test]
    fn force_picker_marks_the_allowed_stages() {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        v.legal = vec!["identify".into(), "chat".into()];
        let mut buf = Buffer::empty(Rect::new(0, 0, 80, 24));
        render_force(&v, buf.area, &mut buf);
        let t = text(&buf);
        assert!(t.contains("1  identify  allowed now"), "{t}");
        assert!(t.contains("7  goodbye"), "{t}");
        assert!(!t.contains("goodbye   allowed"), "{t}");
    }
}
