//! Memory limits of a batch: a per-image decode limit in bytes (checked from the header before
//! any pixel is decoded) and a shared memory budget that workers reserve from before they
//! decode, so a batch of huge images runs fewer images at a time instead of running out of
//! memory.
//!
//! The working memory of scoring one image was measured (docs/reliability.md) at about the
//! decoded size plus [`WORK_BYTES_PER_PIXEL`] per pixel (an 8-bit RGB copy, the f32 channel
//! and blur buffers, masks).

use crate::error::{Error, Result};
use std::path::Path;
use std::sync::{Condvar, Mutex};

/// Default largest decoded image, bytes (2 GiB: a 200-megapixel 8-bit RGB photo, or a
/// 178-megapixel 16-bit RGB one).
pub const DEFAULT_MAX_DECODE_BYTES: u64 = 2 << 30;

/// Working memory of the section pipeline per pixel beyond the decoded image, bytes.
pub const WORK_BYTES_PER_PIXEL: u64 = 14;

/// Peak memory of scoring a `pixels`-pixel image whose decoded form takes `decoded` bytes.
pub fn scoring_bytes(pixels: u64, decoded: u64) -> u64 {
    decoded.saturating_add(pixels.saturating_mul(WORK_BYTES_PER_PIXEL))
}

/// The memory the process may use for images at once: `CUTFACE_MEMORY_BUDGET` (bytes) when
/// set, else 60 % of the memory available — the system's `MemAvailable`, or what the cgroup
/// (v2 `memory.max` less `memory.current`) leaves, whichever is less — else 4 GiB.
pub fn default_budget_bytes() -> u64 {
    if let Some(v) = std::env::var("CUTFACE_MEMORY_BUDGET")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
    {
        return v;
    }
    let system = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let num = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|s| s.trim().parse::<u64>().ok())
    };
    let cgroup = num("/sys/fs/cgroup/memory.max")
        .map(|max| max.saturating_sub(num("/sys/fs/cgroup/memory.current").unwrap_or(0)));
    match (system, cgroup) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => return 4 << 30,
    }
    .saturating_mul(6)
        / 10
}

/// A shared memory budget: [`Budget::reserve`] blocks until the bytes are free, so the number
/// of images in memory at once falls as they grow.
#[derive(Debug)]
pub struct Budget {
    total: u64,
    used: Mutex<u64>,
    freed: Condvar,
}

/// Bytes held from a [`Budget`]; returned when dropped.
#[derive(Debug)]
pub struct Reservation<'a> {
    budget: &'a Budget,
    bytes: u64,
}

impl Budget {
    /// A budget of `total` bytes.
    pub fn new(total: u64) -> Budget {
        Budget {
            total,
            used: Mutex::new(0),
            freed: Condvar::new(),
        }
    }

    /// The total, bytes.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Waits until `bytes` are free and holds them; an amount above the whole budget is an
    /// error naming `path` (it could never run).
    pub fn reserve(&self, path: &Path, bytes: u64) -> Result<Reservation<'_>> {
        if bytes > self.total {
            return Err(Error::image(
                path,
                format!(
                    "scoring it needs about {} MB, above the memory budget of {} MB \
                     (CUTFACE_MEMORY_BUDGET)",
                    bytes >> 20,
                    self.total >> 20
                ),
            ));
        }
        let mut used = self.used.lock().unwrap_or_else(|e| e.into_inner());
        while *used + bytes > self.total {
            used = self.freed.wait(used).unwrap_or_else(|e| e.into_inner());
        }
        *used += bytes;
        Ok(Reservation {
            budget: self,
            bytes,
        })
    }
}

impl Drop for Reservation<'_> {
    fn drop(&mut self) {
        let mut used = self.budget.used.lock().unwrap_or_else(|e| e.into_inner());
        *used -= self.bytes;
        self.budget.freed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reservations_wait_for_each_other_and_oversize_is_refused() {
        let b = Budget::new(100);
        let p = Path::new("x.png");
        assert!(b.reserve(p, 101).unwrap_err().to_string().contains("above"));
        // Two threads each wanting 60 of 100: they must run one after the other, so the
        // largest amount ever held is 60.
        let peak = Mutex::new(0u64);
        let now = Mutex::new(0u64);
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    let _r = b.reserve(p, 60).unwrap();
                    let mut n = now.lock().unwrap();
                    *n += 60;
                    let mut pk = peak.lock().unwrap();
                    *pk = (*pk).max(*n);
                    drop(pk);
                    drop(n);
                    std::thread::sleep(std::time::Duration::from_millis(20));
                    *now.lock().unwrap() -= 60;
                });
            }
        });
        assert_eq!(*peak.lock().unwrap(), 60);
    }
}
