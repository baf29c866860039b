//! One simulated session: the simulator speaks, the tutor answers, poses are
//! attempted with frames from the simulator's draws, until the tutor says
//! goodbye or the turn budget runs out.

use super::simulator::UserSimulator;
use crate::session::script::{Event, FrameSource, ScriptLine};
use crate::session::{Runner, SessionError};
use crate::trainer::TrainerConfig;
use std::path::Path;

#[derive(Debug, Clone)]
pub struct SimOpts {
    /// User turns at most; a session that has not closed by then is cut.
    pub max_turns: usize,
    pub trainer: TrainerConfig,
}

/// What the driver saw, beside the session report.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SimLog {
    pub user_turns: usize,
    pub closed: bool,
    /// Simulator failures (the session goes on with a stock reply).
    pub simulator_errors: Vec<String>,
    pub simulator_ms: Vec<f64>,
}

/// Drive `runner` with `sim`; the caller then calls `runner.finish()`.
pub fn drive(
    runner: &mut Runner<'_>,
    sim: &mut UserSimulator<'_>,
    opts: &SimOpts,
) -> Result<SimLog, SessionError> {
    let source = format!("simulated:{}", sim.bio().name);
    let path = Path::new(&source).to_path_buf();
    runner.begin(&source, Some(&sim.bio().name.clone()))?;
    let mut log = SimLog::default();
    let mut line = 0;
    let mut next = |event| {
        line += 1;
        ScriptLine { line, event }
    };
    // A new face: nobody the tutor knows.
    runner.handle(&next(Event::Face { name: None }), &path)?;
    while log.user_turns < opts.max_turns && !runner.closed() {
        let heard = runner.take_said();
        let t = std::time::Instant::now();
        let text = match sim.reply(&heard, runner.last_stage()) {
            Ok(t) => t,
            Err(e) => {
                log.simulator_errors.push(e.to_string());
                "Sorry, could you say that again?".to_string()
            }
        };
        log.simulator_ms.push(t.elapsed().as_secs_f64() * 1000.0);
        runner.handle(&next(Event::Say { text, expect: None }), &path)?;
        log.user_turns += 1;
        if let Some(pose) = runner.active_pose().cloned() {
            let spec = sim.attempt(&pose, &opts.trainer);
            runner.handle(&next(Event::Frames(FrameSource::Synth(spec))), &path)?;
        }
    }
    log.closed = runner.closed();
    Ok(log)
}
