//! Bounds on floods: token buckets (a rate per second and a burst of one second's worth) that
//! say whether a message may be handled now. What a bucket refuses is answered with an error or
//! dropped, and counted; nothing waits in the server's memory. The clock is passed in (ms), so a
//! bucket's answers are a function of its arrivals.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A token bucket: at most `rate_per_s` messages a second on average, `rate_per_s` at once.
#[derive(Debug, Clone, PartialEq)]
pub struct TokenBucket {
    rate_per_s: f64,
    tokens: f64,
    last_ms: u64,
}

impl TokenBucket {
    /// A full bucket of `rate_per_s` (at least 1) at time `now_ms`.
    #[must_use]
    pub fn new(rate_per_s: u32, now_ms: u64) -> Self {
        let rate_per_s = f64::from(rate_per_s.max(1));
        TokenBucket { rate_per_s, tokens: rate_per_s, last_ms: now_ms }
    }

    /// Takes one token at `now_ms` (a clock that goes back counts as no time): whether the
    /// message may be handled.
    pub fn take(&mut self, now_ms: u64) -> bool {
        let elapsed_s = now_ms.saturating_sub(self.last_ms) as f64 / 1000.0;
        self.last_ms = self.last_ms.max(now_ms);
        self.tokens = (self.tokens + elapsed_s * self.rate_per_s).min(self.rate_per_s);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }

    /// The rate, messages per second.
    #[must_use]
    pub fn rate_per_s(&self) -> f64 {
        self.rate_per_s
    }
}

/// A token bucket shared by the threads that deliver messages, on the wall clock since its
/// start, with the count of what it refused.
#[derive(Debug)]
pub struct Limiter {
    bucket: Mutex<TokenBucket>,
    start: Instant,
    shed: AtomicU64,
    rate: u32,
}

impl Limiter {
    /// A limiter of `rate_per_s` messages a second.
    #[must_use]
    pub fn new(rate_per_s: u32) -> Self {
        Limiter {
            bucket: Mutex::new(TokenBucket::new(rate_per_s, 0)),
            start: Instant::now(),
            shed: AtomicU64::new(0),
            rate: rate_per_s.max(1),
        }
    }

    /// Whether one more message may be handled now; when not, it is counted as shed.
    pub fn allow(&self) -> bool {
        let now_ms = self.start.elapsed().as_millis() as u64;
        let ok = self.bucket.lock().unwrap_or_else(std::sync::PoisonError::into_inner).take(now_ms);
        if !ok {
            self.shed.fetch_add(1, Ordering::Relaxed);
        }
        ok
    }

    /// Messages refused so far.
    #[must_use]
    pub fn shed(&self) -> u64 {
        self.shed.load(Ordering::Relaxed)
    }

    /// The rate, messages per second.
    #[must_use]
    pub fn rate_per_s(&self) -> u32 {
        self.rate
    }

    /// What a query refused by this limiter is told.
    #[must_use]
    pub fn busy(&self, what: &str) -> String {
        format!("server busy: more than {} {what} per second; ask again later", self.rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bucket_lets_a_burst_through_then_its_rate() {
        let mut b = TokenBucket::new(10, 0);
        // A second's worth at once, then nothing until time passes.
        assert_eq!((0..15).filter(|_| b.take(0)).count(), 10);
        assert!(!b.take(50));
        // 100 ms later: one more token; after a long quiet, never more than the burst.
        assert!(b.take(100));
        assert!(!b.take(100));
        assert_eq!((0..50).filter(|_| b.take(60_000)).count(), 10);
        // Over a long flood, the rate: 10 per second for 10 s (the burst included once).
        let mut b = TokenBucket::new(10, 0);
        let passed = (0..100_000u64).filter(|i| b.take(i / 10)).count();
        assert!((100..=111).contains(&passed), "{passed}");
        // A clock that goes back gives nothing.
        let mut b = TokenBucket::new(1, 1000);
        assert!(b.take(1000));
        assert!(!b.take(0));
        assert!(!b.take(1500));
        assert!(b.take(2000));
    }

    #[test]
    fn a_limiter_counts_what_it_refuses() {
        let l = Limiter::new(5);
        let passed = (0..20).filter(|_| l.allow()).count();
        assert!((5..=6).contains(&passed), "{passed}");
        assert_eq!(l.shed(), 20 - passed as u64);
        assert!(l.busy("queries").contains("more than 5 queries per second"));
    }
}
