/*!
Pacing of the node loop, pure (the caller passes the wall time): [`RealtimeClock`] says how many
steps are due so that simulated time follows wall time at the realtime factor, and
[`StatsWindow`] measures steps/s, clouds/s and the achieved factor over a window and sizes the
loop's step chunks from them.
*/

use std::time::{Duration, Instant};

/// A backlog of more than this much wall time is dropped (the simulation runs as fast as it can
/// then, and the stats say so) instead of being caught up in a burst.
pub const MAX_BACKLOG: Duration = Duration::from_millis(250);

/// Simulated time following wall time at `factor`.
#[derive(Clone, Copy, Debug)]
pub struct RealtimeClock {
    /// Wall time of the reference.
    wall: Instant,
    /// Simulated time at `wall`, s.
    sim: f64,
    /// Simulated seconds per wall second.
    factor: f64,
}

impl RealtimeClock {
    /// Starts at simulated time `sim` at wall time `now`.
    pub fn new(now: Instant, sim: f64, factor: f64) -> Self {
        Self { wall: now, sim, factor }
    }

    /// The simulated time the clock asks for at `now`, s.
    pub fn target(&self, now: Instant) -> f64 {
        self.sim + now.saturating_duration_since(self.wall).as_secs_f64() * self.factor
    }

    /// A new factor from `now` on, keeping the simulated time `sim` reached (no jump).
    pub fn set_factor(&mut self, now: Instant, sim: f64, factor: f64) {
        if factor != self.factor {
            *self = Self::new(now, sim, factor);
        }
    }

    /// Steps of `dt` due at `now` with the simulation at `sim`, at most `chunk`. A backlog of
    /// more than [`MAX_BACKLOG`] restarts the clock at `now` (and runs one chunk).
    pub fn due(&mut self, now: Instant, sim: f64, dt: f64, chunk: u64) -> u64 {
        let due = ((self.target(now) - sim) / dt).floor().max(0.0);
        if due * dt > MAX_BACKLOG.as_secs_f64() * self.factor.max(1e-3) {
            *self = Self::new(now, sim, self.factor);
            return chunk;
        }
        (due as u64).min(chunk)
    }

    /// How long to sleep at `now` with the simulation at `sim` stepping by `dt`: until the next
    /// step is due, at most 2 ms, at least 0.2 ms; zero when one is due already. (Waiting only
    /// while the simulation is ahead of the clock, as before, spun a core between steps.)
    pub fn idle(&self, now: Instant, sim: f64, dt: f64) -> Duration {
        let until_due = sim + dt - self.target(now);
        if until_due <= 0.0 {
            return Duration::ZERO;
        }
        Duration::from_secs_f64((until_due / self.factor).clamp(0.0002, 0.002))
    }
}

/// Rates over a window of wall time.
#[derive(Clone, Copy, Debug)]
pub struct StatsWindow {
    start: Instant,
    steps: u64,
    sim: f64,
    published: u64,
}

/// What a window measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    /// Steps per wall second.
    pub steps_per_second: f64,
    /// Clouds published per wall second.
    pub clouds_per_second: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
}

/// Steps per loop turn are about this much of the measured step rate, so that inputs, publishing
/// and signals are served every few ms whatever the count. (GPU steps are queued, not waited
/// for, so the time of one `step` call does not measure them; the rate over a window does.)
pub const TURN: Duration = Duration::from_millis(4);

impl StatsWindow {
    /// A window from `now`, the simulation at `steps` and `sim` seconds, `published` clouds.
    pub fn new(now: Instant, steps: u64, sim: f64, published: u64) -> Self {
        Self { start: now, steps, sim, published }
    }

    /// How long the window has run at `now`.
    pub fn age(&self, now: Instant) -> Duration {
        now.saturating_duration_since(self.start)
    }

    /// The rates since the window's start, and a new window from `now`.
    pub fn roll(&mut self, now: Instant, steps: u64, sim: f64, published: u64) -> Rates {
        let secs = now.saturating_duration_since(self.start).as_secs_f64().max(1e-9);
        let r = Rates {
            steps_per_second: steps.saturating_sub(self.steps) as f64 / secs,
            clouds_per_second: published.saturating_sub(self.published) as f64 / secs,
            realtime_factor: (sim - self.sim) / secs,
        };
        *self = Self::new(now, steps, sim, published);
        r
    }
}

impl Rates {
    /// Steps per loop turn for these rates: [`TURN`] of steps, 1 to 65,536.
    pub fn chunk(&self) -> u64 {
        ((self.steps_per_second * TURN.as_secs_f64()) as u64).clamp(1, 1 << 16)
    }
}

/// The next time of a periodic event at `rate` Hz that was due at `due` and ran at `now`: one
/// period after `due` (the phase kept), or `now` when the turn was more than a period late (the
/// one event missed runs at once, so a late turn costs no event), or one period from now after
/// a stall of several periods (no burst to catch up).
pub fn next_after(due: Instant, now: Instant, rate: f64) -> Instant {
    let period = Duration::from_secs_f64(1.0 / rate.max(1e-3));
    let next = due + period;
    if next >= now {
        next
    } else if next + period >= now {
        now
    } else {
        now + period
    }
}

/// `due` brought forward to at most one period of `rate` from `now`, so that a new, faster rate
/// takes effect at once instead of after the old period (a slower one waits its own period).
pub fn at_most_one_period(due: Instant, now: Instant, rate: f64) -> Instant {
    due.min(now + Duration::from_secs_f64(1.0 / rate.max(1e-3)))
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.001;

    #[test]
    fn steps_follow_wall_time_at_the_factor() {
        let t0 = Instant::now();
        let mut c = RealtimeClock::new(t0, 0.0, 1.0);
        assert_eq!(c.due(t0, 0.0, DT, 1000), 0);
        // 50.5 ms of wall time: 50 steps of 1 ms, bounded by the chunk.
        let t = t0 + Duration::from_micros(50_500);
        assert_eq!(c.due(t, 0.0, DT, 1000), 50);
        assert_eq!(c.due(t, 0.0, DT, 8), 8);
        assert_eq!(c.due(t, 0.050, DT, 1000), 0);
        // Twice real time from here on: 20.2 ms more ask for 40.4 steps, no jump at the switch.
        c.set_factor(t, 0.050, 2.0);
        assert_eq!(c.due(t, 0.050, DT, 1000), 0);
        assert_eq!(c.due(t + Duration::from_micros(20_200), 0.050, DT, 1000), 40);
    }

    #[test]
    fn a_backlog_is_dropped_not_caught_up() {
        let t0 = Instant::now();
        let mut c = RealtimeClock::new(t0, 0.0, 1.0);
        // One second behind (a stall): one chunk, then the clock starts again from there.
        let t = t0 + Duration::from_secs(1);
        assert_eq!(c.due(t, 0.0, DT, 16), 16);
        assert_eq!(c.due(t, 0.0, DT, 1000), 0);
        assert_eq!(c.due(t + Duration::from_micros(10_500), 0.0, DT, 1000), 10);
    }

    #[test]
    fn idle_waits_until_the_next_step_is_due() {
        let t0 = Instant::now();
        let c = RealtimeClock::new(t0, 0.0, 1.0);
        // A step of 1 ms is due when the clock reaches sim + 1 ms.
        assert_eq!(c.idle(t0, 0.0, 0.001), Duration::from_secs_f64(0.001));
        assert_eq!(c.idle(t0 + Duration::from_micros(400), 0.0, 0.001), Duration::from_secs_f64(0.0006));
        assert_eq!(c.idle(t0 + Duration::from_millis(1), 0.0, 0.001), Duration::ZERO);
        assert_eq!(c.idle(t0 + Duration::from_millis(5), 0.0, 0.001), Duration::ZERO);
        // Far ahead: at most 2 ms; almost due: at least 0.2 ms.
        assert_eq!(c.idle(t0, 1.0, 0.001), Duration::from_millis(2));
        assert_eq!(c.idle(t0 + Duration::from_micros(999), 0.0, 0.001), Duration::from_secs_f64(0.0002));
        // At a slow factor the wait is in wall time: 1 ms of simulation is 10 ms at 0.1.
        let slow = RealtimeClock::new(t0, 0.0, 0.1);
        assert_eq!(slow.idle(t0, 0.0, 0.001), Duration::from_millis(2));
    }

    #[test]
    fn the_window_measures_rates_and_sizes_chunks() {
        let t0 = Instant::now();
        let mut w = StatsWindow::new(t0, 100, 0.1, 3);
        let r = w.roll(t0 + Duration::from_millis(500), 1100, 0.6, 18);
        assert_eq!(r, Rates { steps_per_second: 2000.0, clouds_per_second: 30.0, realtime_factor: 1.0 });
        assert_eq!(r.chunk(), 8);
        // The next window starts where this one ended.
        let r = w.roll(t0 + Duration::from_millis(1500), 1100, 0.6, 18);
        assert_eq!((r.steps_per_second, r.chunk()), (0.0, 1));
        assert_eq!(Rates { steps_per_second: 1e12, ..r }.chunk(), 1 << 16);
    }

    #[test]
    fn periodic_events_keep_their_phase_and_never_fall_behind() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        // On time: one period after the last due time (no drift from a late turn).
        assert_eq!(next_after(t0, t0 + ms(3), 100.0), t0 + ms(10));
        // A turn more than a period late: the missed event at once (then the phase of now).
        assert_eq!(next_after(t0, t0 + ms(15), 100.0), t0 + ms(15));
        // A stall of several periods: one period from now, not a burst to catch up.
        assert_eq!(next_after(t0, t0 + ms(35), 100.0), t0 + ms(45));
    }

    #[test]
    fn a_faster_rate_takes_effect_at_once() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        // Due in 1,000 s at 1e-3 Hz; at 30 Hz it is due within 33 ms of now.
        let due = next_after(t0, t0, 1e-3);
        assert_eq!(due, t0 + Duration::from_secs(1000));
        assert!(at_most_one_period(due, t0 + ms(5), 30.0) <= t0 + ms(5) + ms(34));
        // An earlier deadline stays.
        assert_eq!(at_most_one_period(t0 + ms(10), t0, 30.0), t0 + ms(10));
    }
}
