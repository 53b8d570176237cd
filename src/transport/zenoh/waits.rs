//! Where the bridge's lock-step loop spends its time: waiting for the controllers' commands, and
//! serving the observers (encoding and putting their copies, matching their subscriptions, live
//! frames). An observer section in which the thread blocked, a voluntary context switch as the
//! kernel counts it, waited on something: a full link, a lock. Preemption by other processes is an
//! involuntary switch and is not counted, so the count does not move with the machine's load. The
//! thread's CPU time apart, a section's wall time is its own work, the rest preemption or waiting.

use std::time::{Duration, Instant};

use crate::transport::LockStepWaits;

/// The calling thread's voluntary context switches and CPU time (user and system) so far.
fn thread_usage() -> (u64, Duration) {
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage(2) fills the struct it is given; RUSAGE_THREAD is this thread's.
    let ok = unsafe { libc::getrusage(libc::RUSAGE_THREAD, usage.as_mut_ptr()) } == 0;
    if !ok {
        return (0, Duration::ZERO);
    }
    // SAFETY: filled by the successful call above.
    let u = unsafe { usage.assume_init() };
    let micros = |t: libc::timeval| t.tv_sec as u64 * 1_000_000 + t.tv_usec as u64;
    let cpu = Duration::from_micros(micros(u.ru_utime) + micros(u.ru_stime));
    (u.ru_nvcsw as u64, cpu)
}

/// The bridge's running figures.
#[derive(Default)]
pub struct Waits {
    controllers: Duration,
    observers: Duration,
    observers_cpu: Duration,
    sections: u64,
    blocked_sections: u64,
    blocked: Duration,
    longest: Duration,
}

impl Waits {
    /// Runs `f`, an observer section, and books its time and whether it blocked.
    pub fn observers<R>(&mut self, f: impl FnOnce() -> R) -> R {
        let ((switches, cpu), start) = (thread_usage(), Instant::now());
        let r = f();
        let took = start.elapsed();
        let (switches_after, cpu_after) = thread_usage();
        self.sections += 1;
        self.observers += took;
        self.observers_cpu += cpu_after.saturating_sub(cpu);
        self.longest = self.longest.max(took);
        if switches_after > switches {
            self.blocked_sections += 1;
            self.blocked += took;
        }
        r
    }

    /// Books the time a step waited for its commands.
    pub fn controllers(&mut self, took: Duration) {
        self.controllers += took;
    }

    /// The figures over `steps` steps, with the session's `wait_before_drop_us`.
    pub fn report(&self, steps: u64, wait_before_drop_us: u64) -> LockStepWaits {
        LockStepWaits {
            steps,
            waiting_for_controllers_s: self.controllers.as_secs_f64(),
            observer_work_s: self.observers.as_secs_f64(),
            observer_cpu_s: self.observers_cpu.as_secs_f64(),
            observer_sections: self.sections,
            observer_blocked_sections: self.blocked_sections,
            observer_blocked_s: self.blocked.as_secs_f64(),
            observer_longest_section_ms: self.longest.as_secs_f64() * 1e3,
            wait_before_drop_us,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_section_that_sleeps_is_counted_as_blocked_and_one_that_computes_is_not() {
        let mut w = Waits::default();
        w.observers(|| std::thread::sleep(Duration::from_millis(2)));
        let mut x = 0u64;
        w.observers(|| {
            for i in 0..1000 {
                x = x.wrapping_add(std::hint::black_box(i));
            }
        });
        let r = w.report(2, 0);
        assert_eq!(r.observer_sections, 2);
        assert_eq!(r.observer_blocked_sections, 1, "{r:?}");
        assert!(r.observer_blocked_s >= 0.002, "{r:?}");
        assert!(r.observer_longest_section_ms >= 2.0, "{r:?}");
    }
}
