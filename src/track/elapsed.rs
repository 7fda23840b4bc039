//! The time between two timesteps, in the tracker's steps of `dt` seconds (design §9): one
//! step when the client sends no timestamps, `Δ / dt` when it does. The motion model predicts
//! over the whole interval; the patience knobs count it in whole steps.
use thiserror::Error;

/// A timestep's interval since the one before, in steps of `dt`; positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elapsed(f64);

/// Why two timestamps cannot follow each other.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ClockError {
    #[error("timestamp {now} s does not increase on the session's last, {last} s")]
    NotIncreasing { last: f64, now: f64 },
    #[error("the session's timesteps carry timestamps (the last was {last} s); this one has none")]
    Missing { last: f64 },
}

impl Elapsed {
    /// The interval of a timestep without timestamps.
    pub const ONE_STEP: Elapsed = Elapsed(1.0);

    /// From the last timestep's timestamp to this one's, seconds, with a tracker stepping
    /// `dt` seconds. A session that has sent a timestamp must keep sending them, increasing;
    /// a first timestamp (or none at all) is one step.
    pub fn between(last: Option<f64>, now: Option<f64>, dt: f64) -> Result<Elapsed, ClockError> {
        match (last, now) {
            (Some(last), Some(now)) if now <= last => Err(ClockError::NotIncreasing { last, now }),
            (Some(last), Some(now)) => Ok(Elapsed((now - last) / dt)),
            (Some(last), None) => Err(ClockError::Missing { last }),
            (None, _) => Ok(Self::ONE_STEP),
        }
    }

    /// The interval in steps, fractional.
    pub fn steps(self) -> f64 {
        self.0
    }

    /// The interval in the whole steps the patience knobs count: rounded, at least one (a
    /// client's clock jitters, and every timestep is at least one step).
    pub fn whole_steps(self) -> u32 {
        // `as` saturates: a gap of years is u32::MAX steps, not a wrap.
        self.0.round().max(1.0) as u32
    }

    /// The interval in seconds, for a tracker stepping `dt` seconds.
    pub fn seconds(self, dt: f64) -> f64 {
        self.0 * dt
    }
}
