//! Memory limits, checked before the work they bound: a scene's particles against the
//! host's available memory before they are generated, and a backend's arrays
//! ([`crate::backend::ArraySizes`]) against the memory of the device that will hold them
//! before they are allocated. A scene that does not fit is refused with one line saying
//! how much it needs and how much there is, instead of an abort in the allocator.

/// An environment variable that caps the memory blaze counts as available (bytes; a
/// suffix k, M, G or T multiplies by 1024s): to keep a run below what the machine has,
/// and to test the limit.
pub const MEMORY_ENV: &str = "BLAZE_MEMORY_AVAILABLE";

/// The smallest neighbour-list capacity the memory model assumes before the first list
/// build has sized it: the lists of a loose packing.
pub const MIN_MODEL_SLOTS: u32 = 8;

/// [`MEMORY_ENV`] when set: its value in bytes, or why it cannot be read.
fn env_cap() -> Option<Result<u64, String>> {
    let text = std::env::var(MEMORY_ENV).ok()?;
    let t = text.trim();
    let (digits, mult) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let m = match c.to_ascii_uppercase() {
                'K' => 1u64 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => 0,
            };
            (&t[..i], m)
        }
        _ => (t, 1),
    };
    Some(match digits.trim().parse::<u64>() {
        Ok(v) if mult > 0 => Ok(v.saturating_mul(mult)),
        _ => Err(format!("{MEMORY_ENV}={text:?}: expected a number of bytes such as 3000000000 or 3G")),
    })
}

/// The smaller of `a` and `b` where known.
fn min_known(a: Option<u64>, b: Option<u64>) -> Option<u64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, None) | (None, x) => x,
    }
}

/// The host memory a process may still take: `MemAvailable` of `/proc/meminfo`, lowered
/// to what the cgroup's `memory.max` leaves; `None` where neither can be read (not Linux).
fn host_available_system() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        let line = m.lines().find(|l| l.starts_with("MemAvailable:"))?;
        line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
    });
    let read = |f: &str| {
        std::fs::read_to_string(format!("/sys/fs/cgroup/{f}")).ok().and_then(|s| s.trim().parse::<u64>().ok())
    };
    let cgroup = read("memory.max").map(|max| max.saturating_sub(read("memory.current").unwrap_or(0)));
    min_known(meminfo, cgroup)
}

/// Host memory available to this process (see [`host_available_system`]), capped by
/// [`MEMORY_ENV`]; `Err` when that variable cannot be read.
pub fn host_available() -> Result<Option<u64>, String> {
    let cap = env_cap().transpose()?;
    Ok(min_known(host_available_system(), cap))
}

/// `bytes` as GiB with two decimals (MiB below one GiB).
pub fn human(bytes: u64) -> String {
    if bytes >= 1 << 30 {
        format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    }
}

/// Refuses `need` bytes for `what` where `have` (when known) is less.
pub fn check_fits(what: &str, need: u64, have: Option<u64>, place: &str) -> Result<(), String> {
    match have {
        Some(have) if need > have => Err(format!(
            "{what} needs about {} of memory, the {place} has {} available; use fewer particles or a machine with more memory",
            human(need),
            human(have)
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusal_says_what_is_needed_and_what_there_is() {
        let e = check_fits("loading 20000000 particles", 5 << 30, Some(3 << 30), "host").unwrap_err();
        assert_eq!(e, "loading 20000000 particles needs about 5.00 GiB of memory, the host has 3.00 GiB available; use fewer particles or a machine with more memory");
        assert!(check_fits("x", 1 << 20, Some(2 << 20), "host").is_ok());
        assert!(check_fits("x", u64::MAX, None, "host").is_ok());
    }
}
