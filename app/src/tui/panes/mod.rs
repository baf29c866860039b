//! One file per pane. Each draws a [`View`](super::view::View) into a
//! buffer area and nothing else, so each is tested against a `Buffer`.

pub mod help;
pub mod pose;
pub mod recall;
pub mod status;
pub mod timeline;
pub mod transcript;
pub mod working_memory;

use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::{Block, BorderType};

pub fn block(title: &str) -> Block<'_> {
    Block::bordered()
        .border_type(BorderType::Rounded)
        .border_style(Style::default().fg(Color::DarkGray))
        .title(title)
        .title_style(Style::default().add_modifier(Modifier::BOLD))
}

/// Word-wrap `text` to `width` columns (long words are cut).
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let width = width.max(1);
    let mut lines = Vec::new();
    let mut line = String::new();
    let mut len = 0;
    for word in text.split_whitespace() {
        let mut word: Vec<char> = word.chars().collect();
        while word.len() > width {
            if len > 0 {
                lines.push(std::mem::take(&mut line));
                len = 0;
            }
            lines.push(word.drain(..width).collect());
        }
        let w = word.len();
        if len > 0 && len + 1 + w > width {
            lines.push(std::mem::take(&mut line));
            len = 0;
        }
        if len > 0 {
            line.push(' ');
            len += 1;
        }
        line.extend(word);
        len += w;
    }
    if len > 0 || lines.is_empty() {
        lines.push(line);
    }
    lines
}

/// The last `n` values as a one-line sparkline.
pub fn sparkline(values: &[u64], n: usize) -> String {
    const BARS: [char; 8] = ['▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    let tail = &values[values.len().saturating_sub(n)..];
    let max = tail.iter().copied().max().unwrap_or(0).max(1);
    tail.iter()
        .map(|v| BARS[((*v as f64 / max as f64) * 7.0).floor() as usize])
        .collect()
}

/// Cut to `n` characters with an ellipsis.
pub fn cut(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else if n == 0 {
        String::new()
    } else {
        let mut t: String = s.chars().take(n - 1).collect();
        t.push('…');
        t
    }
}

#[cfg(test)]
pub mod testing {
    use ratatui::buffer::Buffer;
    use tutor_engine::{SessionEvent, ToolCall};

    /// A buffer's text, one string per row, trailing spaces trimmed.
    pub fn rows(buf: &Buffer) -> Vec<String> {
        let a = buf.area;
        (0..a.height)
            .map(|y| {
                (0..a.width)
                    .map(|x| buf[(a.x + x, a.y + y)].symbol().to_string())
                    .collect::<String>()
                    .trim_end()
                    .to_string()
            })
            .collect()
    }

    pub fn text(buf: &Buffer) -> String {
        rows(buf).join("\n")
    }

    /// A turn on `tool` that says `utterance`; the rest empty or zero (no
    /// working memory: the pane keeps what it had).
    pub fn turn(tool: ToolCall, utterance: &str) -> SessionEvent {
        SessionEvent::Turn {
            turn: 1,
            line: 1,
            user: String::new(),
            stage: tool.tool(),
            tool,
            intent: None,
            expected: None,
            matched: None,
            oracle: None,
            oracle_match: None,
            utterance: utterance.into(),
            refusals: vec![],
            legal: vec![],
            latency_ms: 0.0,
            first_sentence_ms: None,
            prompt_tokens: 0,
            clock: 0.0,
            prompt_tokens_evaluated: 0,
            working_memory: serde_json::Value::Null,
        }
    }

    pub fn thinking() -> SessionEvent {
        SessionEvent::Thinking {
            line: 0,
            stage: None,
            t: None,
        }
    }

    pub fn session_start(model: &str, threads: u32) -> SessionEvent {
        SessionEvent::SessionStart {
            session_id: "SESSION".into(),
            script: "s".into(),
            title: None,
            model: model.into(),
            threads,
            lang: tutor_engine::Lang::En,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_keeps_every_word() {
        let w = wrap("Stand tall and lift your left foot to your knee", 12);
        assert!(w.iter().all(|l| l.chars().count() <= 12), "{w:?}");
        assert_eq!(
            w.join(" "),
            "Stand tall and lift your left foot to your knee"
        );
        assert_eq!(wrap("abcdefghij", 4), vec!["abcd", "efgh", "ij"]);
    }

    #[test]
    fn sparkline_scales_to_the_largest() {
        assert_eq!(sparkline(&[1, 8, 4], 10), "▁█▄");
        assert_eq!(sparkline(&[5, 1, 2, 3], 2), "▅█");
    }
}
