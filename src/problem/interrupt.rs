//! Ctrl-C during a solve. The first SIGINT asks the running stage to stop at its next
//! iteration: [`crate::problem::solve::run_stage`] then writes the stage's checkpoint and
//! returns [`Error::Interrupted`], so the run can be continued with `--resume`. A second SIGINT
//! ends the process at once (exit code 130).

use std::sync::atomic::{AtomicBool, Ordering};

use solvers::{Control, IterRecord, Observer};

use crate::error::Error;

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Installs the SIGINT handler (once per process; later calls do nothing).
pub fn install() -> Result<(), Error> {
    match ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!(
            "\nelastica: interrupted: stopping at the next iteration (Ctrl-C again to quit now)"
        );
    }) {
        Ok(()) | Err(ctrlc::Error::MultipleHandlers) => Ok(()),
        Err(e) => Err(Error::BadParameter {
            name: "SIGINT handler".into(),
            message: e.to_string(),
        }),
    }
}

/// True once SIGINT was received.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Stops a solver at its next iteration once an interruption was requested.
pub(crate) struct Watch;

impl Observer for Watch {
    fn observe(&mut self, _: &IterRecord) -> Control {
        match requested() {
            true => Control::Stop,
            false => Control::Continue,
        }
    }
}
