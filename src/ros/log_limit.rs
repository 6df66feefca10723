/*!
A bound on the node's warnings: at most [`PER_WINDOW`] in each [`WINDOW`], then one line saying
how many were held back. A flood of bad input (a thousand refused messages a second, ever-new
frame names) otherwise writes megabytes of log and `/rosout` a minute. Pure: the caller passes
the time.
*/

use std::time::{Duration, Instant};

/// Warnings said in full per window.
pub const PER_WINDOW: u32 = 10;
/// The window.
pub const WINDOW: Duration = Duration::from_secs(10);

/// The warnings of the current window.
#[derive(Clone, Copy, Debug)]
pub struct LogLimit {
    start: Instant,
    said: u32,
    held: u64,
}

impl LogLimit {
    /// A first window from `now`.
    pub fn new(now: Instant) -> Self {
        Self { start: now, said: 0, held: 0 }
    }

    /// Whether a warning at `now` is said, and first the line about those held back in the
    /// window before (if any).
    pub fn admit(&mut self, now: Instant) -> (bool, Option<String>) {
        let mut note = None;
        if now.saturating_duration_since(self.start) >= WINDOW {
            if self.held > 0 {
                note = Some(format!("{} more warnings in the last {} s were not logged", self.held, WINDOW.as_secs()));
            }
            *self = Self::new(now);
        }
        if self.said < PER_WINDOW {
            self.said += 1;
            (true, note)
        } else {
            self.held += 1;
            (false, note)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flood_is_cut_to_the_window_and_counted() {
        let t0 = Instant::now();
        let mut l = LogLimit::new(t0);
        let said = (0..1000).filter(|_| l.admit(t0).0).count();
        assert_eq!(said, PER_WINDOW as usize);
        // The next window says how many were held back, then says again.
        let (say, note) = l.admit(t0 + WINDOW);
        assert!(say);
        assert_eq!(note.unwrap(), format!("{} more warnings in the last 10 s were not logged", 1000 - PER_WINDOW));
        assert_eq!(l.admit(t0 + WINDOW).1, None);
    }
}
