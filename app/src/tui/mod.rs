//! `tutor tui`: the operator's console. The engine runs the session on its
//! own thread ([`engine`]); a reader thread turns the terminal's keys into
//! messages; this loop merges both with a tick, updates the [`view::View`]
//! and redraws it. Nothing here waits on the LLM.

pub mod asker;
pub mod demo;
pub mod draw;
pub mod input;
pub mod keys;
pub mod panes;
pub mod view;
pub mod worker;

#[cfg(test)]
mod snapshot_tests;

use crate::wiring::home::Home;
use anyhow::{anyhow, Context, Result};
use clap::Args;
use crossterm::event::{Event, KeyEventKind};
use crossterm::terminal::{
    disable_raw_mode, enable_raw_mode, EnterAlternateScreen, LeaveAlternateScreen,
};
use input::Out;
use ratatui::backend::CrosstermBackend;
use ratatui::Terminal;
use std::io::Write;
use std::path::PathBuf;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};
use tutor_engine::robot::approve::ApprovalHandle;
use worker::{Command, ToUi};

#[derive(Args)]
pub struct TuiArgs {
    /// Replay a script at real speed (JSON lines; see data/scripts/); without
    /// it the session is live and the operator types for the user
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// A TOML file of key bindings [default: $TUTOR_HOME/keys.toml if it exists]
    #[arg(long)]
    pub keys: Option<PathBuf>,
    /// Where the log goes [default: $TUTOR_HOME/logs/tui-<time>.log]
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Seconds between a script's utterances, for whoever watches
    #[arg(long, default_value_t = 1.0)]
    pub gap: f64,
    /// Live: listen on the microphone (else, or when there is none, type)
    #[arg(long, conflicts_with = "script")]
    pub mic: bool,
    /// Input device (a part of its name) for --mic
    #[arg(long, requires = "mic")]
    pub device: Option<String>,
    /// Live: watch each pose through this camera (/dev/videoN)
    #[arg(long, conflicts_with = "script")]
    pub camera: Option<String>,
    /// Frames a second from --camera
    #[arg(long, default_value_t = 10.0)]
    pub camera_fps: f64,
    /// Do not ingest the finished session into the knowledge graph and the RAG index
    #[arg(long)]
    pub no_ingest: bool,
    #[command(flatten)]
    pub senses: crate::wiring::senses::SenseArgs,
    #[command(flatten)]
    pub body: crate::wiring::body::BodyArgs,
    #[command(flatten)]
    pub embed: crate::wiring::embed::EmbedArgs,
    #[command(flatten)]
    pub engine: crate::wiring::engine::EngineArgs,
}

/// Everything the loop hears: the session, the keyboard, the terminal.
// One message at a time through the loop's channel (see `ToUi`).
#[allow(clippy::large_enum_variant)]
pub enum Msg {
    Engine(ToUi),
    Key(crossterm::event::KeyEvent),
    Resize,
}

fn restore_terminal() {
    let _ = disable_raw_mode();
    let _ = crossterm::execute!(
        std::io::stdout(),
        LeaveAlternateScreen,
        crossterm::cursor::Show
    );
}

/// Leaves the terminal as it was, on every way out.
struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        restore_terminal();
    }
}

/// Everything written to stderr (tracing, llama.cpp, ALSA, notes) goes to
/// the log file while the console owns the screen.
struct StderrToLog {
    saved: i32,
}

impl StderrToLog {
    fn new(log: &std::fs::File) -> Result<Self> {
        use std::os::fd::AsRawFd;
        // SAFETY: dup and dup2 on valid descriptors; the saved one is closed in drop.
        let saved = unsafe { libc::dup(2) };
        if saved < 0 || unsafe { libc::dup2(log.as_raw_fd(), 2) } < 0 {
            return Err(anyhow!(
                "cannot send stderr to the log: {}",
                std::io::Error::last_os_error()
            ));
        }
        Ok(StderrToLog { saved })
    }

    fn restore(saved: i32) {
        // SAFETY: `saved` is a descriptor dup'ed from stderr.
        unsafe {
            libc::dup2(saved, 2);
        }
    }
}

impl Drop for StderrToLog {
    fn drop(&mut self) {
        Self::restore(self.saved);
        // SAFETY: ours to close.
        unsafe {
            libc::close(self.saved);
        }
    }
}

fn log_path(home: &Home, args: &TuiArgs) -> Result<PathBuf> {
    if let Some(p) = &args.log {
        return Ok(p.clone());
    }
    let dir = home.root.join("logs");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir.join(format!(
        "tui-{}.log",
        tutor_engine::session::new_session_id()
    )))
}

fn keymap(home: &Home, args: &TuiArgs) -> Result<keys::Keymap> {
    let default = home.root.join("keys.toml");
    match &args.keys {
        Some(p) => keys::Keymap::load(p).map_err(|e| anyhow!(e)),
        None if default.exists() => keys::Keymap::load(&default).map_err(|e| anyhow!(e)),
        None => Ok(keys::Keymap::default()),
    }
}

pub fn run(home: &Home, args: TuiArgs) -> Result<()> {
    let keys = keymap(home, &args)?;
    if let Some(s) = &args.script {
        // Fail before the screen is taken, with the file and line.
        tutor_engine::Script::load(s)?;
    }
    let log_file = log_path(home, &args)?;
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_file)
        .with_context(|| format!("opening the log {}", log_file.display()))?;
    let limits = view::Limits {
        tolerance: args.engine.tolerance,
        hold_s: args.engine.hold,
        time_limit_s: args.engine.time_limit,
    };
    let (tx, rx) = mpsc::channel::<Msg>();
    let (cmd_tx, cmd_rx) = mpsc::channel::<Command>();
    let stderr = StderrToLog::new(&log)?;
    let saved = stderr.saved;
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        // The UI thread's panic ends the program: give the terminal back
        // first. Another thread's goes to the log, and the engine's reaches
        // the screen as a failed session.
        if std::thread::current().name() == Some("main") {
            restore_terminal();
            StderrToLog::restore(saved);
        }
        prev(info);
    }));
    tracing::info!(log = %log_file.display(), "console started");
    let setup = worker::Setup {
        home: home.clone(),
        engine: args.engine.clone(),
        senses: args.senses.clone(),
        body: args.body.clone(),
        embed: args.embed.clone(),
        script: args.script.clone(),
        ingest: !args.no_ingest,
        gap_s: args.gap,
        mic: args.mic.then(|| args.device.clone()),
        camera: args.camera.clone(),
        camera_fps: args.camera_fps,
    };
    let report = {
        // The terminal first: without one no session starts (and no
        // dataset is opened).
        enable_raw_mode().context("the console needs a terminal")?;
        let _guard = TerminalGuard;
        crossterm::execute!(
            std::io::stdout(),
            EnterAlternateScreen,
            crossterm::cursor::Hide
        )?;
        let mut terminal = Terminal::new(CrosstermBackend::new(std::io::stdout()))?;
        let asker = asker::spawn(
            home.clone(),
            args.embed.clone(),
            args.engine.clone(),
            worker::Ui(tx.clone()),
        );
        let _worker = worker::spawn(setup, worker::Ui(tx.clone()), cmd_rx, cmd_tx.clone());
        spawn_reader(tx);
        run_loop(&mut terminal, rx, cmd_tx, Some(asker), &keys, limits)?
    };
    drop(stderr);
    let _ = std::panic::take_hook();
    let mut out = std::io::stdout();
    if let Some(r) = report {
        writeln!(out, "{}", serde_json::to_string(&r)?)?;
    }
    eprintln!("log: {}", log_file.display());
    Ok(())
}

fn spawn_reader(tx: Sender<Msg>) {
    std::thread::Builder::new()
        .name("keys".into())
        .spawn(move || loop {
            let msg = match crossterm::event::read() {
                Ok(Event::Key(k)) if k.kind != KeyEventKind::Release => Msg::Key(k),
                Ok(Event::Resize(..)) => Msg::Resize,
                Ok(_) => continue,
                Err(_) => break,
            };
            if tx.send(msg).is_err() {
                break;
            }
        })
        .expect("spawn the key reader");
}

/// The loop: messages and ticks in, frames out (at most one per 33 ms, and
/// at once after a key). Returns the session's report when it ended.
pub fn run_loop<B: ratatui::backend::Backend>(
    terminal: &mut Terminal<B>,
    rx: mpsc::Receiver<Msg>,
    cmd: Sender<Command>,
    ask: Option<Sender<String>>,
    keys: &keys::Keymap,
    limits: view::Limits,
) -> Result<Option<serde_json::Value>> {
    let start = Instant::now();
    let mut view = view::View::new(limits);
    let mut gate: Option<ApprovalHandle> = None;
    let mut quit_after_end = false;
    let mut last_draw: Option<Instant> = None;
    // Test hook: this key panics the UI thread, to prove the terminal is
    // given back (tests/tests/tui.rs).
    let panic_key = std::env::var("TUTOR_TUI_PANIC_KEY")
        .ok()
        .and_then(|k| k.chars().next());
    loop {
        let mut urgent = false;
        let mut quit = false;
        let first = rx.recv_timeout(Duration::from_millis(50));
        let mut msgs = Vec::new();
        match first {
            Ok(m) => msgs.push(m),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        msgs.extend(rx.try_iter());
        for m in msgs {
            let now = start.elapsed().as_secs_f64();
            match m {
                Msg::Engine(ToUi::Approval(h)) => gate = Some(h),
                Msg::Engine(u) => {
                    let ended = matches!(u, ToUi::Report(_) | ToUi::Failed(_));
                    view.apply(u, now);
                    if ended {
                        urgent = true;
                        quit |= quit_after_end;
                    }
                }
                Msg::Key(k) => {
                    urgent = true;
                    if let (Some(p), crossterm::event::KeyCode::Char(c)) = (panic_key, k.code) {
                        assert!(
                            p != c,
                            "the console panicked on purpose (TUTOR_TUI_PANIC_KEY)"
                        );
                    }
                    for out in input::on_key(&mut view, keys, k) {
                        match out {
                            Out::Send(c) => {
                                let _ = cmd.send(c);
                            }
                            Out::Ask(q) => {
                                let sent = ask.as_ref().is_some_and(|a| a.send(q).is_ok());
                                view.note(if sent {
                                    "asking long-term memory…"
                                } else {
                                    "no memory to ask here"
                                });
                            }
                            Out::ApproveMode(on) => {
                                if let Some(g) = &gate {
                                    g.set(on);
                                } else if on {
                                    view.note("no robot: nothing to approve");
                                }
                                let _ = cmd.send(Command::ApproveMode(on));
                            }
                            Out::ApproveNext | Out::RejectNext => {
                                let done = gate.as_ref().and_then(|g| match out {
                                    Out::ApproveNext => {
                                        g.approve().map(|l| format!("approved: {l}"))
                                    }
                                    _ => g.reject().map(|l| format!("rejected: {l}")),
                                });
                                view.note(
                                    done.unwrap_or_else(|| "no robot action is waiting".into()),
                                );
                            }
                            Out::EndThenQuit => {
                                quit_after_end = true;
                                let _ = cmd.send(Command::End);
                            }
                            Out::Quit => quit = true,
                        }
                    }
                }
                Msg::Resize => urgent = true,
            }
        }
        if quit_after_end && matches!(view.phase, view::Phase::Ended | view::Phase::Failed) {
            quit = true;
        }
        if quit {
            break;
        }
        view.tick(start.elapsed().as_secs_f64());
        if let Some(g) = &gate {
            view.pending = g.pending();
            view.approve = g.is_on();
        }
        if urgent || last_draw.is_none_or(|t| t.elapsed() >= Duration::from_millis(33)) {
            terminal.draw(|f| draw::render(&view, keys, f.area(), f.buffer_mut()))?;
            last_draw = Some(Instant::now());
        }
    }
    Ok(view.report.clone())
}

#[cfg(test)]
mod loop_tests {
    use super::panes::testing;
    use super::*;
    use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
    use ratatui::backend::TestBackend;

    /// The engine is busy in a long LLM turn (it sends nothing); keys still
    /// act at once and the screen still changes.
    #[test]
    fn keys_act_while_the_engine_is_busy() {
        let (tx, rx) = mpsc::channel::<Msg>();
        let (cmd_tx, cmd_rx) = mpsc::channel::<Command>();
        let busy = std::thread::spawn(move || {
            let ev = |e| Msg::Engine(ToUi::Event(e));
            tx.send(ev(testing::session_start("m", 2))).unwrap();
            tx.send(ev(testing::thinking())).unwrap();
            std::thread::sleep(Duration::from_millis(300));
            let key = |c| Msg::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE));
            let sent = Instant::now();
            tx.send(key('p')).unwrap();
            let cmd = cmd_rx.recv_timeout(Duration::from_secs(5)).unwrap();
            let took = sent.elapsed();
            std::thread::sleep(Duration::from_millis(200));
            let cc = Msg::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL));
            tx.send(cc).unwrap();
            let cc = Msg::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL));
            tx.send(cc).unwrap();
            // The session never answers: a real LLM could still be writing.
            std::thread::sleep(Duration::from_millis(500));
            (cmd, took)
        });
        let mut term = Terminal::new(TestBackend::new(100, 30)).unwrap();
        let limits = view::Limits {
            tolerance: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
        };
        let report = run_loop(
            &mut term,
            rx,
            cmd_tx,
            None,
            &keys::Keymap::default(),
            limits,
        )
        .unwrap();
        assert!(report.is_none());
        let (cmd, took) = busy.join().unwrap();
        assert_eq!(cmd, Command::Pause);
        assert!(took < Duration::from_millis(500), "the pause took {took:?}");
        let screen = format!("{}", term.backend());
        assert!(screen.contains("PAUSED"), "{screen}");
        assert!(
            screen.contains("tutor …▌"),
            "the reply is still being written: {screen}"
        );
    }
}
