//! The console's memory questions on a thread of their own: the operator
//! asks while the session goes on (the engine thread may be in a long LLM
//! turn), and the answer comes back as a message. One question at a time,
//! by the same path as `tutor ask` ([`crate::cmd::ask::answer`]): the code
//! first, else the real model with the home's prompt cache.

use super::worker::{ToUi, Ui};
use crate::wiring::embed::EmbedArgs;
use crate::wiring::engine::EngineArgs;
use crate::wiring::home::Home;
use std::sync::mpsc::{self, Sender};
use tutor_engine::memory::qa::{AskOpts, Method};

/// What came back for one question.
#[derive(Debug, Clone, PartialEq)]
pub struct Answered {
    pub question: String,
    /// The answer, or why there is none.
    pub answer: Result<String, String>,
    pub method: &'static str,
    pub ms: f64,
}

/// Starts the thread; questions go in through the returned sender. A
/// console on the FAKE model answers only what the code understands: the
/// fake's replies are the session's, not answers.
pub fn spawn(home: Home, embed: EmbedArgs, engine: EngineArgs, ui: Ui) -> Sender<String> {
    let (tx, rx) = mpsc::channel::<String>();
    std::thread::Builder::new()
        .name("memory-questions".into())
        .spawn(move || {
            let method = Method::GraphQuery;
            let opts = AskOpts::defaults(method);
            let model = engine.fake_llm.is_none().then_some(&engine);
            for question in rx {
                let t = std::time::Instant::now();
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    crate::cmd::ask::answer(&home, &question, &opts, &embed, model, true)
                }));
                let answer = match r {
                    Ok(Ok(a)) => Ok(a.answer),
                    Ok(Err(e)) => Err(format!("{e:#}")),
                    Err(_) => Err("answering panicked (see the log)".into()),
                };
                if let Err(e) = &answer {
                    tracing::warn!(%question, "memory question failed: {e}");
                }
                let done = Answered {
                    question,
                    answer,
                    method: method.as_str(),
                    ms: t.elapsed().as_secs_f64() * 1e3,
                };
                if ui.send(ToUi::Answered(done)).is_err() {
                    break;
                }
            }
        })
        .expect("spawn the memory-questions thread");
    tx
}
