//! Keys to intents. Pure: it changes the view's own state (help, the line
//! being typed, scrolling) and says what the loop must do; the loop sends
//! commands to the engine and works the approval gate.

use super::keys::{Action, Keymap};
use super::view::{Input, Phase, View};
use super::worker::Command;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use tutor_engine::Tool;

#[derive(Debug, Clone, PartialEq)]
pub enum Out {
    Send(Command),
    /// A question for long-term memory (answered beside the session).
    Ask(String),
    ApproveMode(bool),
    ApproveNext,
    RejectNext,
    /// End the session cleanly, then quit once it has ended.
    EndThenQuit,
    Quit,
}

pub fn on_key(view: &mut View, keys: &Keymap, e: KeyEvent) -> Vec<Out> {
    let ctrl_c = e.code == KeyCode::Char('c') && e.modifiers.contains(KeyModifiers::CONTROL);
    if ctrl_c {
        // Once: end cleanly and quit. Twice: quit now (every finished turn
        // is already on disk).
        if !view.live() || view.phase == Phase::Ending {
            return vec![Out::Quit];
        }
        view.phase = Phase::Ending;
        view.note("ending the session… (Ctrl-C again quits at once)");
        return vec![Out::EndThenQuit];
    }
    if view.help {
        view.help = false;
        return vec![];
    }
    match view.input.take() {
        Some(Input::Say(t)) => return line(view, e, t, Input::Say, |t| Out::Send(Command::Say(t))),
        Some(Input::Mark(t)) => {
            return line(view, e, t, Input::Mark, |t| Out::Send(Command::Mark(t)))
        }
        Some(Input::Ask(t)) => return line(view, e, t, Input::Ask, Out::Ask),
        Some(Input::Force) => {
            if let KeyCode::Char(c @ '1'..='7') = e.code {
                let tool = Tool::ALL[c as usize - '1' as usize];
                return vec![Out::Send(Command::Force(tool))];
            }
            if e.code != KeyCode::Esc {
                view.input = Some(Input::Force);
            }
            return vec![];
        }
        Some(Input::ConfirmQuit) => {
            return match e.code {
                KeyCode::Char('y') | KeyCode::Char('Y') | KeyCode::Enter => {
                    view.phase = Phase::Ending;
                    view.note("ending the session, then quitting…");
                    vec![Out::EndThenQuit]
                }
                _ => vec![],
            };
        }
        None => {}
    }
    let Some(action) = keys.action(&e) else {
        return vec![];
    };
    let live = view.live();
    match action {
        Action::Help => view.help = true,
        Action::Quit if !live => return vec![Out::Quit],
        Action::Quit => view.input = Some(Input::ConfirmQuit),
        Action::ScrollUp => view.scroll += 5,
        Action::ScrollDown => view.scroll = view.scroll.saturating_sub(5),
        // Memory is asked before, during and after a session (after the
        // ingest, about the user who just left).
        Action::Ask => view.input = Some(Input::Ask(String::new())),
        _ if !live => view.note("the session has ended; q quits"),
        Action::Pause => {
            view.paused = !view.paused;
            view.note(if view.paused {
                "paused: the agent takes no turns; typed words wait for resume"
            } else {
                "resumed"
            });
            return vec![Out::Send(if view.paused {
                Command::Pause
            } else {
                Command::Resume
            })];
        }
        Action::Say => view.input = Some(Input::Say(String::new())),
        Action::Mark => view.input = Some(Input::Mark(String::new())),
        Action::Force => view.input = Some(Input::Force),
        Action::SkipPose => return vec![Out::Send(Command::SkipPose)],
        Action::RepeatPose => return vec![Out::Send(Command::RepeatPose)],
        Action::Approve => {
            view.approve = !view.approve;
            view.note(if view.approve {
                "approve mode: each robot action waits for y (approve) or n (reject)"
            } else {
                "approve mode off: waiting actions go to the robot"
            });
            return vec![Out::ApproveMode(view.approve)];
        }
        Action::ApproveNext => return vec![Out::ApproveNext],
        Action::RejectNext => return vec![Out::RejectNext],
        Action::End => {
            view.phase = Phase::Ending;
            view.note("ending the session: writing the summary and ingesting…");
            return vec![Out::Send(Command::End)];
        }
    }
    vec![]
}

/// Editing a line: Enter sends it, Esc drops it.
fn line(
    view: &mut View,
    e: KeyEvent,
    mut t: String,
    mode: fn(String) -> Input,
    send: fn(String) -> Out,
) -> Vec<Out> {
    match e.code {
        KeyCode::Enter => {
            let t = t.trim().to_string();
            return match (&mode(String::new()), t.is_empty()) {
                (Input::Say(_) | Input::Ask(_), true) => vec![],
                _ => vec![send(t)],
            };
        }
        KeyCode::Esc => return vec![],
        KeyCode::Backspace => {
            t.pop();
        }
        KeyCode::Char(c) if !e.modifiers.contains(KeyModifiers::CONTROL) => t.push(c),
        _ => {}
    }
    view.input = Some(mode(t));
    vec![]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::view::Limits;

    fn key(c: char) -> KeyEvent {
        KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE)
    }

    fn code(c: KeyCode) -> KeyEvent {
        KeyEvent::new(c, KeyModifiers::NONE)
    }

    fn running() -> View {
        let mut v = View::new(Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        });
        v.phase = Phase::Running;
        v
    }

    #[test]
    fn typing_an_utterance() {
        let (mut v, k) = (running(), Keymap::default());
        assert!(on_key(&mut v, &k, key('t')).is_empty());
        for c in "hi p".chars() {
            on_key(&mut v, &k, key(c));
        }
        on_key(&mut v, &k, code(KeyCode::Backspace));
        assert_eq!(
            v.input,
            Some(Input::Say("hi ".into())),
            "keys type, not act"
        );
        let out = on_key(&mut v, &k, code(KeyCode::Enter));
        assert_eq!(out, vec![Out::Send(Command::Say("hi".into()))]);
        assert_eq!(v.input, None);
    }

    #[test]
    fn controls() {
        let (mut v, k) = (running(), Keymap::default());
        assert_eq!(
            on_key(&mut v, &k, key('p')),
            vec![Out::Send(Command::Pause)]
        );
        assert!(v.paused);
        assert_eq!(
            on_key(&mut v, &k, key('p')),
            vec![Out::Send(Command::Resume)]
        );
        assert_eq!(
            on_key(&mut v, &k, key('s')),
            vec![Out::Send(Command::SkipPose)]
        );
        assert_eq!(
            on_key(&mut v, &k, key('r')),
            vec![Out::Send(Command::RepeatPose)]
        );
        on_key(&mut v, &k, key('f'));
        assert_eq!(
            on_key(&mut v, &k, key('7')),
            vec![Out::Send(Command::Force(Tool::Goodbye))]
        );
        assert_eq!(on_key(&mut v, &k, key('a')), vec![Out::ApproveMode(true)]);
        assert_eq!(on_key(&mut v, &k, key('y')), vec![Out::ApproveNext]);
        assert_eq!(on_key(&mut v, &k, key('n')), vec![Out::RejectNext]);
        on_key(&mut v, &k, key('m'));
        on_key(&mut v, &k, key('x'));
        assert_eq!(
            on_key(&mut v, &k, code(KeyCode::Enter)),
            vec![Out::Send(Command::Mark("x".into()))]
        );
        on_key(&mut v, &k, key('?'));
        assert!(v.help);
        assert!(
            on_key(&mut v, &k, key('s')).is_empty(),
            "a key only closes the help"
        );
        assert!(!v.help);
        assert!(on_key(&mut v, &k, key('q')).is_empty());
        assert_eq!(v.input, Some(Input::ConfirmQuit));
        assert_eq!(on_key(&mut v, &k, key('y')), vec![Out::EndThenQuit]);
    }

    /// Memory is asked while the session runs and after it ended; an empty
    /// question asks nothing.
    #[test]
    fn asking_memory_during_and_after_a_session() {
        let (mut v, k) = (running(), Keymap::default());
        on_key(&mut v, &k, key('k'));
        for c in "who is at level 2?".chars() {
            on_key(&mut v, &k, key(c));
        }
        assert_eq!(v.input, Some(Input::Ask("who is at level 2?".into())));
        assert_eq!(
            on_key(&mut v, &k, code(KeyCode::Enter)),
            vec![Out::Ask("who is at level 2?".into())]
        );
        v.phase = Phase::Ended;
        on_key(&mut v, &k, key('k'));
        assert!(on_key(&mut v, &k, code(KeyCode::Enter)).is_empty());
        on_key(&mut v, &k, key('k'));
        on_key(&mut v, &k, key('x'));
        assert_eq!(
            on_key(&mut v, &k, code(KeyCode::Enter)),
            vec![Out::Ask("x".into())]
        );
    }

    #[test]
    fn ctrl_c_ends_then_quits_at_once() {
        let (mut v, k) = (running(), Keymap::default());
        let cc = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(on_key(&mut v, &k, cc), vec![Out::EndThenQuit]);
        assert_eq!(on_key(&mut v, &k, cc), vec![Out::Quit]);
    }
}
