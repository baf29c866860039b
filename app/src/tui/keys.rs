//! The console's keys: defaults, and a TOML file that rebinds them
//! (`--keys FILE`, else `$TUTOR_HOME/keys.toml` when it exists):
//!
//! ```toml
//! pause = "space"
//! say = "i"
//! force = "ctrl-f"
//! ```

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use std::path::Path;

/// What a key does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    Pause,
    Say,
    SkipPose,
    RepeatPose,
    Force,
    Approve,
    ApproveNext,
    RejectNext,
    Mark,
    Ask,
    End,
    Help,
    Quit,
    ScrollUp,
    ScrollDown,
}

impl Action {
    pub const ALL: [Action; 15] = [
        Action::Pause,
        Action::Say,
        Action::SkipPose,
        Action::RepeatPose,
        Action::Force,
        Action::Approve,
        Action::ApproveNext,
        Action::RejectNext,
        Action::Mark,
        Action::Ask,
        Action::End,
        Action::Help,
        Action::Quit,
        Action::ScrollUp,
        Action::ScrollDown,
    ];

    /// The name in the keys file.
    pub fn name(self) -> &'static str {
        match self {
            Action::Pause => "pause",
            Action::Say => "say",
            Action::SkipPose => "skip_pose",
            Action::RepeatPose => "repeat_pose",
            Action::Force => "force",
            Action::Approve => "approve_mode",
            Action::ApproveNext => "approve_next",
            Action::RejectNext => "reject_next",
            Action::Mark => "mark",
            Action::Ask => "ask_memory",
            Action::End => "end",
            Action::Help => "help",
            Action::Quit => "quit",
            Action::ScrollUp => "scroll_up",
            Action::ScrollDown => "scroll_down",
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Action::Pause => "pause / resume the agent",
            Action::Say => "type an utterance (as the user)",
            Action::SkipPose => "skip the pose in progress",
            Action::RepeatPose => "repeat the pose (timer restarts)",
            Action::Force => "force a stage (the stage rules apply)",
            Action::Approve => "approve mode: robot actions wait",
            Action::ApproveNext => "approve the next robot action",
            Action::RejectNext => "reject the next robot action",
            Action::Mark => "mark this moment in the log",
            Action::Ask => "ask long-term memory (as `tutor ask`)",
            Action::End => "end the session (summary + ingest)",
            Action::Help => "this help",
            Action::Quit => "quit (ends the session first)",
            Action::ScrollUp => "scroll the transcript back",
            Action::ScrollDown => "scroll the transcript forward",
        }
    }

    fn default_key(self) -> &'static str {
        match self {
            Action::Pause => "p",
            Action::Say => "t",
            Action::SkipPose => "s",
            Action::RepeatPose => "r",
            Action::Force => "f",
            Action::Approve => "a",
            Action::ApproveNext => "y",
            Action::RejectNext => "n",
            Action::Mark => "m",
            Action::Ask => "k",
            Action::End => "e",
            Action::Help => "?",
            Action::Quit => "q",
            Action::ScrollUp => "pageup",
            Action::ScrollDown => "pagedown",
        }
    }
}

/// A key with its modifiers, as written in the keys file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Key {
    pub code: KeyCode,
    pub ctrl: bool,
    pub alt: bool,
}

/// The highest function key a terminal sends.
const MAX_FUNCTION_KEY: u8 = 12;

/// The longest key name accepted ("ctrl-alt-backspace" is 18).
pub const MAX_KEY_BYTES: usize = 32;

impl Key {
    pub fn parse(s: &str) -> Result<Key, String> {
        let mut ctrl = false;
        let mut alt = false;
        let mut rest = s.trim();
        if rest.len() > MAX_KEY_BYTES {
            let head: String = rest.chars().take(16).collect();
            return Err(format!(
                "key {head:?}… is {} bytes long; a key is at most {MAX_KEY_BYTES} (e.g. ctrl-alt-pagedown)",
                rest.len()
            ));
        }
        // Prefixes are matched in place: lowercasing the rest once per prefix
        // made a long chain of them quadratic (found by `tutor bench fuzz`).
        let has = |r: &str, p: &str| {
            r.len() >= p.len() && r.as_bytes()[..p.len()].eq_ignore_ascii_case(p.as_bytes())
        };
        loop {
            if has(rest, "ctrl-") {
                ctrl = true;
                rest = &rest[5..];
            } else if has(rest, "alt-") {
                alt = true;
                rest = &rest[4..];
            } else {
                break;
            }
        }
        let lower = rest.to_ascii_lowercase();
        let code = match lower.as_str() {
            "space" => KeyCode::Char(' '),
            "enter" => KeyCode::Enter,
            "esc" => KeyCode::Esc,
            "tab" => KeyCode::Tab,
            "backspace" => KeyCode::Backspace,
            "pageup" => KeyCode::PageUp,
            "pagedown" => KeyCode::PageDown,
            "up" => KeyCode::Up,
            "down" => KeyCode::Down,
            "left" => KeyCode::Left,
            "right" => KeyCode::Right,
            "home" => KeyCode::Home,
            "end" => KeyCode::End,
            f if f.starts_with('f') && f.len() > 1 && f[1..].parse::<u8>().is_ok() => {
                let n: u8 = f[1..].parse().expect("checked");
                // Terminals send F1-F12; a binding to F99 could never fire.
                if !(1..=MAX_FUNCTION_KEY).contains(&n) {
                    return Err(format!(
                        "unknown key {s:?}: function keys are f1-f{MAX_FUNCTION_KEY}"
                    ));
                }
                KeyCode::F(n)
            }
            _ if rest.chars().count() == 1 => {
                let c = rest.chars().next().expect("one char");
                KeyCode::Char(if ctrl { c.to_ascii_lowercase() } else { c })
            }
            _ => {
                return Err(format!(
                "unknown key {s:?}: use one character, space, enter, esc, tab, pageup, pagedown, \
                 up, down, left, right, home, end or f1-f12, with ctrl- or alt- before it"
            ))
            }
        };
        Ok(Key { code, ctrl, alt })
    }

    pub fn matches(&self, e: &KeyEvent) -> bool {
        let ctrl = e.modifiers.contains(KeyModifiers::CONTROL);
        let alt = e.modifiers.contains(KeyModifiers::ALT);
        let code = match e.code {
            KeyCode::Char(c) if ctrl => KeyCode::Char(c.to_ascii_lowercase()),
            c => c,
        };
        code == self.code && ctrl == self.ctrl && alt == self.alt
    }

    pub fn label(&self) -> String {
        let base = match self.code {
            KeyCode::Char(' ') => "space".to_string(),
            KeyCode::Char(c) => c.to_string(),
            KeyCode::F(n) => format!("F{n}"),
            KeyCode::PageUp => "PgUp".into(),
            KeyCode::PageDown => "PgDn".into(),
            other => format!("{other:?}"),
        };
        format!(
            "{}{}{base}",
            if self.ctrl { "C-" } else { "" },
            if self.alt { "M-" } else { "" }
        )
    }
}

#[derive(Debug, Clone)]
pub struct Keymap {
    keys: Vec<(Action, Key)>,
}

impl Default for Keymap {
    fn default() -> Self {
        Keymap {
            keys: Action::ALL
                .iter()
                .map(|a| (*a, Key::parse(a.default_key()).expect("default keys parse")))
                .collect(),
        }
    }
}

impl Keymap {
    /// The defaults with a keys file's bindings over them.
    pub fn load(path: &Path) -> Result<Keymap, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read the keys file {}: {e}", path.display()))?;
        Keymap::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    pub fn parse(text: &str) -> Result<Keymap, String> {
        let table: toml::Table = text.parse().map_err(|e| format!("not TOML: {e}"))?;
        let mut map = Keymap::default();
        for (name, value) in &table {
            let action = Action::ALL
                .into_iter()
                .find(|a| a.name() == name)
                .ok_or_else(|| {
                    format!(
                        "unknown action {name:?}; actions are: {}",
                        Action::ALL.map(|a| a.name()).join(", ")
                    )
                })?;
            let key = value
                .as_str()
                .ok_or_else(|| format!("{name}: the key must be a string, like \"p\""))
                .and_then(|s| Key::parse(s).map_err(|e| format!("{name}: {e}")))?;
            for (a, k) in map.keys.iter_mut() {
                if *a == action {
                    *k = key;
                }
            }
        }
        for (i, (a, k)) in map.keys.iter().enumerate() {
            if let Some((b, _)) = map.keys[i + 1..].iter().find(|(_, l)| l == k) {
                return Err(format!(
                    "{} and {} are both bound to {}",
                    a.name(),
                    b.name(),
                    k.label()
                ));
            }
        }
        Ok(map)
    }

    pub fn action(&self, e: &KeyEvent) -> Option<Action> {
        self.keys
            .iter()
            .find(|(_, k)| k.matches(e))
            .map(|(a, _)| *a)
    }

    pub fn key(&self, a: Action) -> Key {
        self.keys
            .iter()
            .find(|(b, _)| *b == a)
            .map(|(_, k)| *k)
            .expect("every action has a key")
    }

    pub fn label(&self, a: Action) -> String {
        self.key(a).label()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn press(c: char) -> KeyEvent {
        KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE)
    }

    #[test]
    fn defaults_and_rebinding() {
        let m = Keymap::default();
        assert_eq!(m.action(&press('p')), Some(Action::Pause));
        let m = Keymap::parse("pause = \"space\"\nforce = \"ctrl-f\"\n").unwrap();
        assert_eq!(m.action(&press(' ')), Some(Action::Pause));
        assert_eq!(m.action(&press('p')), None);
        let ctrl_f = KeyEvent::new(KeyCode::Char('f'), KeyModifiers::CONTROL);
        assert_eq!(m.action(&ctrl_f), Some(Action::Force));
        assert_eq!(m.action(&press('f')), None);
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        let e = Keymap::parse("jump = \"j\"").unwrap_err();
        assert!(e.contains("unknown action \"jump\""), "{e}");
        let e = Keymap::parse("pause = \"q\"").unwrap_err();
        assert!(e.contains("pause and quit are both bound to q"), "{e}");
        let e = Keymap::parse("pause = \"hyper-x\"").unwrap_err();
        assert!(e.contains("pause: unknown key"), "{e}");
        let e = Keymap::parse("pause = 3").unwrap_err();
        assert!(e.contains("must be a string"), "{e}");
        let e = Keymap::parse("pause = \"f99\"").unwrap_err();
        assert!(e.contains("function keys are f1-f12"), "{e}");
        let e = Keymap::parse("pause = \"f0\"").unwrap_err();
        assert!(e.contains("function keys are f1-f12"), "{e}");
        assert!(Keymap::parse("pause = \"f12\"").is_ok());
    }
}
