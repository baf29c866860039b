//! The pose being trained: each joint's error against the tolerance as a
//! bar, the worst joint marked, the hold timer and the time limit, and a
//! stick figure of the keypoints the trainer scored.

use super::block;
use crate::tui::view::{PoseView, View};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Line as Segment};
use ratatui::widgets::{Paragraph, Widget};
use tutor_engine::trainer::Joint;

/// COCO-17 limbs.
const LIMBS: [(usize, usize); 16] = [
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
    (5, 6),
    (5, 7),
    (7, 9),
    (6, 8),
    (8, 10),
    (5, 11),
    (6, 12),
    (11, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
];

fn short(j: Joint) -> &'static str {
    match j {
        Joint::Neck => "neck",
        Joint::LeftShoulder => "L sho",
        Joint::RightShoulder => "R sho",
        Joint::LeftElbow => "L elb",
        Joint::RightElbow => "R elb",
        Joint::LeftWrist => "L wri",
        Joint::RightWrist => "R wri",
        Joint::LeftKnee => "L kne",
        Joint::RightKnee => "R kne",
    }
}

/// Bars for errors from 0 to twice the tolerance; the tolerance is the `│`.
fn bar(error: Option<f64>, tolerance: f64, width: usize) -> (String, Color) {
    let Some(e) = error else {
        return ("·".repeat(width), Color::DarkGray);
    };
    let scale = (tolerance * 2.0).max(1.0);
    let filled = ((e / scale).min(1.0) * width as f64).round() as usize;
    let mark = ((tolerance / scale) * width as f64).round() as usize;
    let s: String = (0..width)
        .map(|i| match (i < filled, i == mark) {
            (true, _) => '█',
            (false, true) => '│',
            (false, false) => '·',
        })
        .collect();
    (
        s,
        if e <= tolerance {
            Color::Green
        } else {
            Color::Red
        },
    )
}

fn figure(p: &PoseView, area: Rect, buf: &mut Buffer) {
    let seen: Vec<&[f64; 3]> = p.keypoints.iter().filter(|k| k[2] > 0.2).collect();
    if seen.len() < 2 {
        Paragraph::new(Line::styled(
            "no one seen",
            Style::default().fg(Color::DarkGray),
        ))
        .render(area, buf);
        return;
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for k in &seen {
        x0 = x0.min(k[0]);
        x1 = x1.max(k[0]);
        y0 = y0.min(k[1]);
        y1 = y1.max(k[1]);
    }
    // Square the box so the figure keeps its proportions (a cell is about
    // twice as tall as it is wide).
    let span = (x1 - x0).max(y1 - y0).max(1e-6);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let aspect = (area.width as f64 / (area.height as f64 * 2.0)).max(0.1);
    let half_y = span / 2.0 * 1.05;
    let half_x = half_y * aspect;
    let color = if p.within {
        Color::Green
    } else {
        Color::Yellow
    };
    let kp = p.keypoints.clone();
    Canvas::default()
        .marker(Marker::Braille)
        .x_bounds([cx - half_x, cx + half_x])
        .y_bounds([-(cy + half_y), -(cy - half_y)])
        .paint(move |ctx| {
            for (a, b) in LIMBS {
                let (Some(p), Some(q)) = (kp.get(a), kp.get(b)) else {
                    continue;
                };
                if p[2] > 0.2 && q[2] > 0.2 {
                    ctx.draw(&Segment {
                        x1: p[0],
                        y1: -p[1],
                        x2: q[0],
                        y2: -q[1],
                        color,
                    });
                }
            }
        })
        .render(area, buf);
}

pub fn render(view: &View, area: Rect, buf: &mut Buffer) {
    let title = match &view.pose {
        Some(p) => {
            let lvl = p.level.map(|l| format!(" · level {l}")).unwrap_or_default();
            let state = match p.result {
                Some(true) => " · held",
                Some(false) => " · not held",
                None => "",
            };
            format!(" Pose: {}{lvl}{state} ", p.name)
        }
        None => " Pose ".into(),
    };
    let b = block(&title);
    let inner = b.inner(area);
    b.render(area, buf);
    let Some(p) = &view.pose else {
        Paragraph::new(Line::styled(
            "(no pose yet)",
            Style::default().fg(Color::DarkGray),
        ))
        .render(inner, buf);
        return;
    };
    let tol = view.limits.tolerance;
    // Bars need about 22 columns; the figure gets the rest when it is worth it.
    let fig_w = if inner.width >= 34 {
        (inner.width - 22).min(inner.height * 2 + 4)
    } else {
        0
    };
    let bars_w = inner.width - fig_w;
    let bar_w = (bars_w as usize).saturating_sub(5 + 1 + 5 + 1).max(3);
    let mut lines: Vec<Line> = Vec::new();
    for (i, j) in Joint::ALL.iter().enumerate() {
        let e = p.errors.get(i).copied().flatten();
        let (b, color) = bar(e, tol, bar_w);
        let worst = p.worst.as_deref() == Some(j.name());
        let mut name = Style::default().fg(Color::Gray);
        if worst {
            name = Style::default()
                .fg(Color::Red)
                .add_modifier(Modifier::BOLD | Modifier::REVERSED);
        }
        let value = e
            .map(|e| format!("{e:>4.0}°"))
            .unwrap_or_else(|| "   - ".into());
        lines.push(Line::from(vec![
            Span::styled(format!("{:<5}", short(*j)), name),
            Span::raw(" "),
            Span::styled(b, Style::default().fg(color)),
            Span::styled(
                value,
                if worst {
                    Style::default().add_modifier(Modifier::BOLD)
                } else {
                    Style::default()
                },
            ),
        ]));
    }
    let hold = format!("hold {:.1}/{:.0} s", p.held_s, view.limits.hold_s);
    let time = format!("{:.0}/{:.0} s", p.elapsed_s, view.limits.time_limit_s);
    let hold_style = if p.within {
        Style::default()
            .fg(Color::Green)
            .add_modifier(Modifier::BOLD)
    } else {
        Style::default()
    };
    let late = p.elapsed_s > view.limits.time_limit_s * 0.8;
    lines.push(Line::from(vec![
        Span::styled(hold, hold_style),
        Span::raw(" · "),
        Span::styled(
            time,
            if late {
                Style::default().fg(Color::Red)
            } else {
                Style::default()
            },
        ),
    ]));
    Paragraph::new(lines).render(
        Rect {
            width: bars_w,
            ..inner
        },
        buf,
    );
    if fig_w > 0 {
        let fig = Rect {
            x: inner.x + bars_w,
            width: fig_w,
            ..inner
        };
        figure(p, fig, buf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::panes::testing::rows;
    use crate::tui::view::Limits;
    use crate::tui::worker::ToUi;
    use tutor_engine::SessionEvent;

    #[test]
    fn bars_worst_joint_timer_and_figure() {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        v.event(
            &SessionEvent::PoseStart {
                pose: "tree".into(),
                level: 1,
                utterance: "Stand on one leg.".into(),
            },
            0.0,
        );
        let errors = [2.0, 10.0, 12.0, 5.0, 6.0, 8.0, 9.0, 55.0]
            .into_iter()
            .map(Some)
            .chain([None]);
        v.event(
            &SessionEvent::Frame {
                t: 3.0,
                pose: "tree".into(),
                errors: Joint::ALL.into_iter().zip(errors).collect(),
                worst_joint: Some(Joint::LeftKnee),
                within: false,
                held_s: 0.0,
                elapsed_s: 3.0,
            },
            0.0,
        );
        v.apply(ToUi::Keypoints(crate::tui::demo::figure()), 0.0);
        let mut buf = Buffer::empty(Rect::new(0, 0, 44, 12));
        render(&v, buf.area, &mut buf);
        let r = rows(&buf);
        assert!(r[0].contains("Pose: tree · level 1"), "{r:#?}");
        assert!(r[1].starts_with("│neck"), "{r:#?}");
        assert!(r[8].contains("L kne") && r[8].contains("55°"), "{r:#?}");
        assert!(r[9].contains("R kne") && r[9].contains(" - "), "{r:#?}");
        assert!(r[10].contains("hold 0.0/10 s · 3/60 s"), "{r:#?}");
        let worst = &buf[(1, 8)];
        assert!(
            worst.modifier.contains(Modifier::REVERSED),
            "the worst joint stands out"
        );
        assert_eq!(buf[(7, 8)].fg, Color::Red, "over tolerance is red");
        assert_eq!(buf[(7, 1)].fg, Color::Green, "within tolerance is green");
        let braille = r
            .iter()
            .flat_map(|l| l.chars())
            .filter(|c| ('\u{2801}'..='\u{28ff}').contains(c))
            .count();
        assert!(braille > 10, "a stick figure is drawn: {r:#?}");
    }
}
