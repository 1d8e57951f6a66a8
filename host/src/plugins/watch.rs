//! What the host is running now, for those who must tell when something
//! goes wrong in-process: the watchdog thread (a message past its budget),
//! the fatal-signal and exit handlers (a plugin ending the process) and the
//! Ctrl-C handler (a plugin that does not return).
//!
//! The running message is kept in atomics and a fixed byte buffer, written
//! without allocating when a message starts and read by a signal handler
//! with nothing but `write(2)`.

use std::path::Path;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Room for "controller `…` (plugin `…`) in `…`".
const LABEL_CAPACITY: usize = 240;

static LABEL: [AtomicU8; LABEL_CAPACITY] = [const { AtomicU8::new(0) }; LABEL_CAPACITY];
static LABEL_LEN: AtomicUsize = AtomicUsize::new(0);
static RUNNING: AtomicBool = AtomicBool::new(false);
static STEP: AtomicU64 = AtomicU64::new(0);
/// When the running message started, ns after [`epoch`].
static STARTED_NS: AtomicU64 = AtomicU64::new(0);
/// Its budget, ns.
static BUDGET_NS: AtomicU64 = AtomicU64::new(u64::MAX);
/// Counts messages, so the watchdog tells one from the next.
static SEQUENCE: AtomicU64 = AtomicU64::new(0);
/// Set when the host itself exits (an exit during a message is then not
/// the plugin's).
static HOST_EXITING: AtomicBool = AtomicBool::new(false);
/// The record being written, for the crash message.
static RECORD: OnceLock<String> = OnceLock::new();
/// Whether the running message's instance is in a child process.
static ISOLATED: AtomicBool = AtomicBool::new(false);

fn epoch() -> Instant {
    static EPOCH: OnceLock<Instant> = OnceLock::new();
    *EPOCH.get_or_init(Instant::now)
}

fn now_ns() -> u64 {
    epoch().elapsed().as_nanos() as u64
}

/// Marks a message as running until dropped.
#[must_use = "the message counts as running until this is dropped"]
pub struct Running(());

impl Drop for Running {
    fn drop(&mut self) {
        RUNNING.store(false, Ordering::Release);
    }
}

/// Marks `controller` (of `plugin`) as running `message` at `step`,
/// started at `started` and due by `deadline`, until the returned guard is
/// dropped. Allocates nothing and reads no clock.
pub fn enter(
    controller: &str,
    plugin: &str,
    message: &str,
    step: u64,
    (started, deadline): (Instant, Instant),
    isolated: bool,
) -> Running {
    RUNNING.store(false, Ordering::Release);
    ISOLATED.store(isolated, Ordering::Relaxed);
    let mut len = 0;
    for part in [
        "controller `",
        controller,
        "` (plugin `",
        plugin,
        "`) in `",
        message,
        "`",
    ] {
        for &byte in part.as_bytes() {
            if len < LABEL_CAPACITY {
                LABEL[len].store(byte, Ordering::Relaxed);
                len += 1;
            }
        }
    }
    LABEL_LEN.store(len, Ordering::Relaxed);
    STEP.store(step, Ordering::Relaxed);
    let since_epoch = started.saturating_duration_since(epoch()).as_nanos() as u64;
    STARTED_NS.store(since_epoch, Ordering::Relaxed);
    let budget = deadline.saturating_duration_since(started).as_nanos();
    BUDGET_NS.store(u64::try_from(budget).unwrap_or(u64::MAX), Ordering::Relaxed);
    SEQUENCE.fetch_add(1, Ordering::Relaxed);
    RUNNING.store(true, Ordering::Release);
    Running(())
}

/// The label bytes (a stack copy, usable in a signal handler).
fn label_bytes(out: &mut [u8; LABEL_CAPACITY]) -> usize {
    let len = LABEL_LEN.load(Ordering::Relaxed).min(LABEL_CAPACITY);
    for (k, slot) in out.iter_mut().enumerate().take(len) {
        *slot = LABEL[k].load(Ordering::Relaxed);
    }
    len
}

/// The message running now: "controller `…` (plugin `…`) in `…`", its
/// step, and how long it has run, s.
pub fn current() -> Option<(String, u64, f64)> {
    if !RUNNING.load(Ordering::Acquire) {
        return None;
    }
    let mut bytes = [0u8; LABEL_CAPACITY];
    let len = label_bytes(&mut bytes);
    let elapsed = now_ns().saturating_sub(STARTED_NS.load(Ordering::Relaxed)) as f64 * 1e-9;
    Some((
        String::from_utf8_lossy(&bytes[..len]).into_owned(),
        STEP.load(Ordering::Relaxed),
        elapsed,
    ))
}

/// Starts (once) the watchdog thread: it warns when a message runs past
/// its budget, and every `repeat` after, naming the controller and the
/// message. In-process plugins cannot be stopped; it only tells.
pub fn start_watchdog(repeat: Duration) {
    static STARTED: OnceLock<()> = OnceLock::new();
    STARTED.get_or_init(|| {
        let spawned = std::thread::Builder::new()
            .name("gantry-watchdog".to_owned())
            .spawn(move || watchdog(repeat));
        if let Err(error) = spawned {
            log::warn!("no watchdog: {error}");
        }
    });
}

fn watchdog(repeat: Duration) {
    let mut warned: Option<(u64, Instant)> = None;
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let sequence = SEQUENCE.load(Ordering::Relaxed);
        let Some((label, step, elapsed)) = current() else {
            continue;
        };
        let budget = BUDGET_NS.load(Ordering::Relaxed) as f64 * 1e-9;
        if elapsed <= budget {
            continue;
        }
        let due = match warned {
            Some((seen, at)) if seen == sequence => at.elapsed() >= repeat,
            _ => true,
        };
        if due {
            let then = if ISOLATED.load(Ordering::Relaxed) {
                "its process is killed once the grace period is over"
            } else {
                "an in-process plugin cannot be stopped; `isolation = \"process\"` would be"
            };
            log::warn!(
                "{label} at step {step} has run for {elapsed:.1} s, past its budget of {budget:.3} s ({then})"
            );
            warned = Some((sequence, Instant::now()));
        }
    }
}

/// Tells the exit handler that the host itself is ending the process.
pub fn host_exiting() {
    HOST_EXITING.store(true, Ordering::Relaxed);
}

/// Appends `text` to `buffer` at `*len`, as much as fits.
fn push(buffer: &mut [u8], len: &mut usize, text: &[u8]) {
    for &byte in text {
        if *len < buffer.len() {
            buffer[*len] = byte;
            *len += 1;
        }
    }
}

/// Appends `n` in decimal.
fn push_number(buffer: &mut [u8], len: &mut usize, mut n: u64) {
    let mut digits = [0u8; 20];
    let mut k = digits.len();
    loop {
        k -= 1;
        digits[k] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    push(buffer, len, &digits[k..]);
}

/// Writes what was running when the process ends by `what`, to stderr,
/// with `write(2)` only.
fn tell_crash(what: &[u8]) {
    let mut out = [0u8; 1024];
    let mut len = 0;
    push(&mut out, &mut len, b"\ngantry: ");
    push(&mut out, &mut len, what);
    if RUNNING.load(Ordering::Acquire) {
        let mut label = [0u8; LABEL_CAPACITY];
        let n = label_bytes(&mut label);
        push(&mut out, &mut len, b" while ");
        push(&mut out, &mut len, &label[..n]);
        push(&mut out, &mut len, b" ran, at step ");
        push_number(&mut out, &mut len, STEP.load(Ordering::Relaxed));
        push(
            &mut out,
            &mut len,
            b": that plugin crashed the process (run it with `isolation = \"process\"` to contain it)",
        );
    } else {
        push(
            &mut out,
            &mut len,
            b" in the host, outside any plugin: a bug in Gantry (please report it)",
        );
    }
    if let Some(record) = RECORD.get() {
        push(&mut out, &mut len, b"; the record ");
        push(&mut out, &mut len, record.as_bytes());
        push(&mut out, &mut len, b" holds every step finished before");
    }
    push(&mut out, &mut len, b"\n");
    // SAFETY: write(2) on stderr with a buffer we own; async-signal-safe.
    unsafe {
        libc::write(2, out.as_ptr().cast(), len);
    }
}

/// The exit code of a process that crashed (see [`crate::cli`]).
pub const CRASH_EXIT_CODE: i32 = 4;

#[cfg(unix)]
extern "C" fn on_fatal_signal(signal: libc::c_int) {
    let what: &[u8] = match signal {
        libc::SIGSEGV => b"fatal signal SIGSEGV (invalid memory access or stack overflow)",
        libc::SIGBUS => b"fatal signal SIGBUS (bad memory access)",
        libc::SIGILL => b"fatal signal SIGILL (illegal instruction)",
        libc::SIGFPE => b"fatal signal SIGFPE (arithmetic fault)",
        libc::SIGABRT => b"abort (SIGABRT: an abort, a failed allocation or a stack overflow)",
        _ => b"fatal signal",
    };
    tell_crash(what);
    // SAFETY: _exit is async-signal-safe.
    unsafe { libc::_exit(CRASH_EXIT_CODE) }
}

#[cfg(unix)]
extern "C" fn on_exit() {
    if RUNNING.load(Ordering::Acquire) && !HOST_EXITING.load(Ordering::Relaxed) {
        tell_crash(b"the process was ended by exit()");
        // SAFETY: _exit is async-signal-safe; we are already exiting.
        unsafe { libc::_exit(CRASH_EXIT_CODE) }
    }
}

/// Installs (once, for the thread that runs plugins) the handlers that
/// name the running instance when the process dies in-process: fatal
/// signals on an alternate stack (so a stack overflow is caught too), and
/// `exit()` called by a plugin. `record` is the record being written.
pub fn install_crash_handlers(record: Option<&Path>) {
    if let Some(record) = record {
        let _ = RECORD.set(record.display().to_string());
    }
    epoch();
    #[cfg(unix)]
    {
        static INSTALLED: OnceLock<()> = OnceLock::new();
        INSTALLED.get_or_init(|| {
            const ALT_STACK: usize = 256 * 1024;
            let stack: &'static mut [u8] = Box::leak(vec![0u8; ALT_STACK].into_boxed_slice());
            // SAFETY: a leaked buffer that outlives the thread; sigaction
            // with a handler that only writes and exits.
            unsafe {
                let alt = libc::stack_t {
                    ss_sp: stack.as_mut_ptr().cast(),
                    ss_flags: 0,
                    ss_size: ALT_STACK,
                };
                libc::sigaltstack(&alt, std::ptr::null_mut());
                for signal in [
                    libc::SIGSEGV,
                    libc::SIGBUS,
                    libc::SIGILL,
                    libc::SIGFPE,
                    libc::SIGABRT,
                ] {
                    let mut action: libc::sigaction = std::mem::zeroed();
                    action.sa_sigaction = on_fatal_signal as extern "C" fn(libc::c_int) as usize;
                    action.sa_flags = libc::SA_ONSTACK;
                    libc::sigemptyset(&mut action.sa_mask);
                    libc::sigaction(signal, &action, std::ptr::null_mut());
                }
                libc::atexit(on_exit);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_running_message_is_named_until_it_returns() {
        let now = Instant::now();
        let running = enter("left", "sine", "step", 41, (now, now), false);
        let (label, step, elapsed) = current().unwrap();
        assert_eq!(label, "controller `left` (plugin `sine`) in `step`");
        assert_eq!(step, 41);
        assert!(elapsed >= 0.0);
        drop(running);
        assert!(current().is_none());
        let mut out = [0u8; 32];
        let mut len = 0;
        push_number(&mut out, &mut len, 1_234_567);
        push_number(&mut out, &mut len, 0);
        assert_eq!(&out[..len], b"12345670");
    }
}
