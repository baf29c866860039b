//! The whole screen: a header, the panes, and a footer with the keys or the
//! line being typed. Below 80×24 it says so instead of drawing a mess.

use super::keys::{Action, Keymap};
use super::panes::{self, cut};
use super::view::{Input, Phase, View};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget, Wrap};

pub const MIN_W: u16 = 80;
pub const MIN_H: u16 = 24;

pub fn render(view: &View, keys: &Keymap, area: Rect, buf: &mut Buffer) {
    if area.width < MIN_W || area.height < MIN_H {
        let msg = format!(
            "The console needs at least {MIN_W}×{MIN_H}; this terminal is {}×{}. Make it bigger (q quits).",
            area.width, area.height
        );
        Paragraph::new(msg)
            .wrap(Wrap { trim: true })
            .render(area, buf);
        return;
    }
    let [head, body, foot] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(0),
        Constraint::Length(1),
    ])
    .areas(area);
    header(view, head, buf);
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(body);
    let timeline_h = (body.height / 4).clamp(4, 12);
    let [transcript, timeline, status] = Layout::vertical([
        Constraint::Min(4),
        Constraint::Length(timeline_h),
        Constraint::Length(9),
    ])
    .areas(left);
    let [pose, wm, recall] = Layout::vertical([
        Constraint::Length(12),
        Constraint::Fill(3),
        Constraint::Fill(2),
    ])
    .areas(right);
    panes::transcript::render(view, transcript, buf);
    panes::timeline::render(view, timeline, buf);
    panes::status::render(view, status, buf);
    panes::pose::render(view, pose, buf);
    panes::working_memory::render(view, wm, buf);
    panes::recall::render(view, recall, buf);
    footer(view, keys, foot, buf);
    if view.help {
        panes::help::render_help(keys, body, buf);
    } else if view.input == Some(Input::Force) {
        panes::help::render_force(view, body, buf);
    }
}

fn header(view: &View, area: Rect, buf: &mut Buffer) {
    let phase = match view.phase {
        Phase::Loading => ("loading", Color::Yellow),
        Phase::Running => ("running", Color::Green),
        Phase::ScriptDone => ("script done", Color::Cyan),
        Phase::Ending => ("ending…", Color::Yellow),
        Phase::Ended => ("ended", Color::Blue),
        Phase::Failed => ("failed", Color::Red),
    };
    let what = view.title.clone().unwrap_or_else(|| view.source.clone());
    let mut spans = vec![
        Span::styled(
            " tutor ",
            Style::default()
                .fg(Color::Black)
                .bg(Color::Green)
                .add_modifier(Modifier::BOLD),
        ),
        Span::raw(" "),
        Span::styled(
            phase.0,
            Style::default().fg(phase.1).add_modifier(Modifier::BOLD),
        ),
        Span::raw(format!(" · {} · {:.1} s", cut(&what, 40), view.clock)),
    ];
    if view.paused {
        spans.push(Span::styled(
            " PAUSED ",
            Style::default()
                .fg(Color::Black)
                .bg(Color::Yellow)
                .add_modifier(Modifier::BOLD),
        ));
    }
    if view.approve {
        spans.push(Span::raw(" "));
        spans.push(Span::styled(
            format!(" APPROVE {} waiting ", view.pending.len()),
            Style::default()
                .fg(Color::Black)
                .bg(Color::Magenta)
                .add_modifier(Modifier::BOLD),
        ));
        if let Some(next) = view.pending.first() {
            spans.push(Span::raw(format!(" next: {}", cut(next, 30))));
        }
    }
    Paragraph::new(Line::from(spans)).render(area, buf);
}

fn footer(view: &View, keys: &Keymap, area: Rect, buf: &mut Buffer) {
    let key = Style::default()
        .fg(Color::Cyan)
        .add_modifier(Modifier::BOLD);
    let line = match &view.input {
        Some(Input::Say(t)) => Line::from(vec![
            Span::styled("say (as the user) ▸ ", key),
            Span::raw(format!("{t}▌")),
            Span::styled(
                "  Enter sends · Esc cancels",
                Style::default().fg(Color::DarkGray),
            ),
        ]),
        Some(Input::Mark(t)) => Line::from(vec![
            Span::styled("mark: note ▸ ", key),
            Span::raw(format!("{t}▌")),
            Span::styled(
                "  Enter marks · Esc cancels",
                Style::default().fg(Color::DarkGray),
            ),
        ]),
        Some(Input::Ask(t)) => Line::from(vec![
            Span::styled("ask memory ▸ ", key),
            Span::raw(format!("{t}▌")),
            Span::styled(
                "  Enter asks · Esc cancels",
                Style::default().fg(Color::DarkGray),
            ),
        ]),
        Some(Input::ConfirmQuit) => Line::styled(
            "End the session (summary and ingest) and quit? y / n",
            Style::default()
                .fg(Color::Yellow)
                .add_modifier(Modifier::BOLD),
        ),
        Some(Input::Force) => Line::styled("force: press 1-7", key),
        None => {
            if let Some(n) = &view.notice {
                Line::styled(
                    cut(n, area.width as usize),
                    Style::default().fg(Color::Yellow),
                )
            } else {
                let hint = |a: Action, what: &str| {
                    vec![
                        Span::styled(keys.label(a), key),
                        Span::raw(format!(" {what}  ")),
                    ]
                };
                let mut s = Vec::new();
                for (a, w) in [
                    (Action::Say, "say"),
                    (Action::Pause, if view.paused { "resume" } else { "pause" }),
                    (Action::SkipPose, "skip"),
                    (Action::RepeatPose, "repeat"),
                    (Action::Force, "force"),
                    (Action::Approve, "approve"),
                    (Action::Mark, "mark"),
                    (Action::End, "end"),
                    (Action::Help, "help"),
                    (Action::Quit, "quit"),
                ] {
                    s.extend(hint(a, w));
                }
                Line::from(s)
            }
        }
    };
    Paragraph::new(line).render(area, buf);
}
