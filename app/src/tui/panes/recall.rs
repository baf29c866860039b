//! What long-term memory gave for this user: the facts the greeting and the
//! plan were built on.

use super::{block, wrap};
use crate::tui::view::View;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Paragraph, Widget};

pub fn render(view: &View, area: Rect, buf: &mut Buffer) {
    let b = block(" Memory of this user ");
    let inner = b.inner(area);
    b.render(area, buf);
    let dim = Style::default().fg(Color::DarkGray);
    let mut lines: Vec<Line> = Vec::new();
    match (
        &view.recalled,
        view.working_memory
            .as_ref()
            .and_then(|w| w["user_name"].as_str()),
    ) {
        (Some(r), _) => {
            let level = r.level.map(|l| format!(", level {l}")).unwrap_or_default();
            let head = format!("{}: {} earlier sessions{level}", r.user, r.sessions);
            for l in wrap(&head, inner.width as usize) {
                lines.push(Line::styled(
                    l,
                    Style::default().add_modifier(Modifier::BOLD),
                ));
            }
            for fact in r.facts.lines().filter(|l| !l.trim().is_empty()) {
                for l in wrap(fact, inner.width as usize) {
                    lines.push(Line::raw(l));
                }
            }
        }
        (None, Some(name)) => lines.push(Line::styled(
            format!("nothing remembered about {name}: a new user"),
            dim,
        )),
        (None, None) => lines.push(Line::styled("(nobody identified yet)", dim)),
    }
    lines.truncate(inner.height as usize);
    Paragraph::new(lines).render(inner, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::panes::testing::rows;
    use crate::tui::view::Limits;
    use tutor_engine::session::event::Recollected;
    use tutor_engine::SessionEvent;

    #[test]
    fn shows_the_recalled_facts() {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        v.event(
            &SessionEvent::Recalled {
                name: "Marco".into(),
                recollection: Some(Recollected {
                    user: "Marco".into(),
                    sessions: 2,
                    facts: "Marco likes cycling.\nMarco failed the tree pose.".into(),
                    level: Some(2),
                }),
            },
            0.0,
        );
        let mut buf = Buffer::empty(Rect::new(0, 0, 40, 6));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(
            r[1].contains("Marco: 2 earlier sessions, level 2"),
            "{r:#?}"
        );
        assert!(r[2].contains("Marco likes cycling."), "{r:#?}");
        assert!(r[3].contains("Marco failed the tree pose."), "{r:#?}");
    }
}
