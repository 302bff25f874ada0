//! What a signal does to a render. Before the frame loop runs (reading a scene, which may be a
//! FIFO, planning, a long set-up) nothing is written yet, so the process exits at once. In the
//! loop the first signal stops it after the frame in flight, or between two substeps of a long
//! frame, and lets the sinks finish what is playable; a second signal exits at once. Either way
//! the temporaries of unfinished files are removed, so only whole files remain.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::sim::Interrupt;

/// A stop request and where the run is.
#[derive(Debug, Default)]
pub struct Stop {
    requested: Arc<AtomicBool>,
    in_loop: AtomicBool,
}

/// What the signal handler does now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnSignal {
    /// Exit the process (after [`crate::output::atomic::remove_live`]).
    ExitNow,
    /// The loop stops after the frame in flight.
    AfterFrame,
}

impl Stop {
    /// Record a signal and say what to do with it.
    pub fn signal(&self) -> OnSignal {
        let again = self.requested.swap(true, Ordering::SeqCst);
        if again || !self.in_loop.load(Ordering::SeqCst) {
            OnSignal::ExitNow
        } else {
            OnSignal::AfterFrame
        }
    }

    /// Whether a stop was asked for.
    pub fn requested(&self) -> bool {
        self.requested.load(Ordering::SeqCst)
    }

    /// The request as the simulation sees it.
    pub fn interrupt(&self) -> Interrupt {
        Interrupt::new(Arc::clone(&self.requested))
    }

    /// Whether the frame loop (and the sinks' finish after it) is running: a signal then waits
    /// for the frame in flight.
    pub(crate) fn set_in_loop(&self, running: bool) {
        self.in_loop.store(running, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signal_outside_the_loop_exits_and_inside_it_waits_for_the_frame_once() {
        let s = Stop::default();
        assert_eq!(s.signal(), OnSignal::ExitNow);
        let s = Stop::default();
        s.set_in_loop(true);
        assert_eq!(s.signal(), OnSignal::AfterFrame);
        assert!(s.requested() && s.interrupt().requested());
        assert_eq!(s.signal(), OnSignal::ExitNow);
    }
}
