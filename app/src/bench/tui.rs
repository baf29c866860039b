//! `tutor bench tui`: how long drawing one console frame takes, on the
//! recorded session's view (with a long transcript and a reply streaming),
//! into ratatui's test backend: layout, every pane, and the diff against the
//! previous frame. The reference in the same run is a plain full-screen
//! paragraph of the same size, which is what any ratatui frame costs at least.

use crate::tui::{demo, draw, keys::Keymap, view::Who, worker::ToUi};
use anyhow::Result;
use ratatui::backend::TestBackend;
use ratatui::widgets::{Paragraph, Widget};
use ratatui::Terminal;
use std::time::Instant;
use tutor_engine::session::Percentiles;

fn time(frames: usize, mut draw: impl FnMut(usize)) -> Percentiles {
    let ms: Vec<f64> = (0..frames)
        .map(|i| {
            let t = Instant::now();
            draw(i);
            t.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    Percentiles::of(&ms)
}

pub fn run(frames: usize) -> Result<()> {
    let keys = Keymap::default();
    let mut view = demo::view_at(30);
    // A long session: the transcript has to be wrapped and cut every frame.
    for i in 0..500 {
        let e = crate::tui::view::Entry {
            who: if i % 2 == 0 { Who::User } else { Who::Tutor },
            text: format!("turn {i}: keep your left knee out to the side and breathe slowly"),
        };
        view.transcript.push(e);
    }
    view.event(
        &tutor_engine::SessionEvent::Thinking {
            line: 0,
            stage: None,
            t: None,
        },
        0.0,
    );
    println!("size     frames  median_ms  p95_ms  reference_median_ms  ratio");
    for (w, h) in [(200u16, 60u16), (100, 30), (80, 24)] {
        let mut term = Terminal::new(TestBackend::new(w, h))?;
        // Every frame differs: a reply piece arrives and the clock moves.
        let console = time(frames, |i| {
            view.apply(ToUi::Piece(" and".into()), i as f64);
            view.clock = i as f64 * 0.1;
            term.draw(|f| draw::render(&view, &keys, f.area(), f.buffer_mut()))
                .expect("draw");
        });
        let mut reference = Terminal::new(TestBackend::new(w, h))?;
        let text: String = (0..h)
            .map(|r| format!("{}\n", "x".repeat(w as usize - (r as usize % 3))))
            .collect();
        let base = time(frames, |i| {
            let t = if i % 2 == 0 {
                text.as_str()
            } else {
                &text[1..]
            };
            reference
                .draw(|f| Paragraph::new(t).render(f.area(), f.buffer_mut()))
                .expect("draw");
        });
        println!(
            "{w}x{h:<5} {frames:>6}  {:>9.3}  {:>6.3}  {:>19.3}  {:>5.1}",
            console.median,
            console.p95,
            base.median,
            console.median / base.median.max(1e-9)
        );
    }
    println!("target: a 200x60 frame in at most 16 ms");
    Ok(())
}
