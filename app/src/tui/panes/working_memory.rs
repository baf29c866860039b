//! The working memory the manager puts in every prompt, live.

use super::{block, cut, wrap};
use crate::tui::view::View;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};
use serde_json::Value;

fn list(v: &Value) -> String {
    match v.as_array() {
        Some(a) if a.is_empty() => "-".into(),
        Some(a) => a
            .iter()
            .filter_map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        None => v.as_str().map(String::from).unwrap_or_else(|| match v {
            Value::Null => "-".into(),
            other => other.to_string(),
        }),
    }
}

pub fn render(view: &View, area: Rect, buf: &mut Buffer) {
    let b = block(" Working memory ");
    let inner = b.inner(area);
    b.render(area, buf);
    let Some(wm) = &view.working_memory else {
        Paragraph::new(Line::styled(
            "(before the first turn)",
            Style::default().fg(Color::DarkGray),
        ))
        .render(inner, buf);
        return;
    };
    let key = Style::default().fg(Color::DarkGray);
    let w = inner.width as usize;
    let name = match (wm["user_name"].as_str(), wm["known_user"].as_bool()) {
        (Some(n), Some(true)) => format!("{n} (returning)"),
        (Some(n), _) => n.to_string(),
        (None, _) => "-".into(),
    };
    let rows = [
        ("user", name),
        ("status", list(&wm["status"]).replace('_', " ")),
        ("level", list(&wm["training_level"])),
        ("pose", list(&wm["current_pose"])),
        ("left", list(&wm["poses_remaining"])),
        ("shown", list(&wm["poses_shown"])),
        ("failed", list(&wm["poses_failed"])),
    ];
    let mut lines: Vec<Line> = rows
        .iter()
        .map(|(k, v)| {
            Line::from(vec![
                Span::styled(format!("{k:<7}"), key),
                Span::raw(cut(v, w.saturating_sub(7))),
            ])
        })
        .collect();
    if let Some(goal) = wm["current_goal"].as_str().filter(|g| !g.is_empty()) {
        for (i, l) in wrap(goal, w.saturating_sub(7)).into_iter().enumerate() {
            lines.push(Line::from(vec![
                Span::styled(if i == 0 { "goal   " } else { "       " }, key),
                Span::raw(l),
            ]));
        }
    }
    Paragraph::new(lines).render(inner, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::panes::testing::{self, rows};
    use crate::tui::view::Limits;
    use serde_json::json;
    use tutor_engine::{SessionEvent, ToolCall};

    #[test]
    fn shows_the_fields_the_prompt_gets() {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        let mut buf = Buffer::empty(Rect::new(0, 0, 36, 10));
        render(&v, buf.area, &mut buf);
        assert!(rows(&buf)[1].contains("before the first turn"));
        let mut turn = testing::turn(ToolCall::Plan { level: 1 }, "ok");
        if let SessionEvent::Turn { working_memory, .. } = &mut turn {
            *working_memory = json!({"user_name": "Ada", "known_user": true, "status": "training_started",
            "training_level": 1, "poses_remaining": ["tree", "warrior"], "poses_shown": [], "poses_failed": [],
            "current_pose": null, "current_goal": "show the next pose"});
        }
        v.event(&turn, 0.0);
        let mut buf = Buffer::empty(Rect::new(0, 0, 36, 10));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[1].contains("user   Ada (returning)"), "{r:#?}");
        assert!(r[2].contains("status training started"), "{r:#?}");
        assert!(r[5].contains("left   tree, warrior"), "{r:#?}");
        assert!(r[8].contains("goal   show the next pose"), "{r:#?}");
    }
}
