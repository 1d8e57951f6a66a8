//! Process-isolated plugin instances (`isolation = "process"`): the same
//! plugin library, unchanged, runs in a child `gantry plugin-process`; its
//! lifecycle messages and host calls travel over shared memory
//! (`channel`, encoded by `wire`). When the child dies (abort,
//! segfault, stack overflow, out of memory, `exit`) or overruns a message's
//! budget plus a grace period (then it is killed), only that instance is
//! disabled, with the signal or exit status and the last lines of its
//! stderr.

mod calls;
mod channel;
pub mod child;
mod protocol;
mod wire;

use std::collections::VecDeque;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use gantry_plugin_api::abi::{self, HostApi};

use self::channel::Channel;
pub use self::protocol::{Done, Message};
use self::wire::{Reader, Writer};

/// Lines of a child's stderr kept for its failure report.
const STDERR_LINES: usize = 12;

/// How long the host waits, past a message's budget, before it kills the
/// child.
pub const GRACE: Duration = Duration::from_secs(1);

/// One plugin instance's child process, seen from the host.
pub struct PluginProcess {
    child: Child,
    channel: Channel,
    /// A copy of the child's last message (read while the reply is written
    /// into the shared buffer).
    scratch: Vec<u8>,
    /// The last lines of the child's stderr.
    stderr: Arc<Mutex<VecDeque<String>>>,
}

/// Why waiting for the child stopped.
enum Gone {
    /// It ended by itself.
    Exited(ExitStatus),
    /// The host killed it past its budget and grace, this long into the
    /// message.
    Killed(Duration),
}

/// The `gantry` executable that runs plugin processes: `GANTRY_EXE`, or
/// this one.
fn gantry_exe() -> Result<PathBuf, String> {
    match std::env::var_os("GANTRY_EXE") {
        Some(exe) => Ok(PathBuf::from(exe)),
        None => std::env::current_exe()
            .map_err(|e| format!("cannot find the gantry executable to run plugin processes: {e}")),
    }
}

impl PluginProcess {
    /// Starts a child that loads `library`; its stderr lines are echoed
    /// with `label` in front.
    pub fn spawn(library: &Path, label: &str) -> Result<Self, String> {
        let channel = Channel::create().map_err(|e| format!("cannot create shared memory: {e}"))?;
        let level = log::max_level().to_string().to_lowercase();
        let mut command = Command::new(gantry_exe()?);
        command
            .arg("plugin-process")
            .arg("--library")
            .arg(library)
            .arg("--fd")
            .arg(channel.fd().to_string())
            .env("RUST_LOG", level)
            .stdin(Stdio::null())
            .stdout(Stdio::inherit())
            .stderr(Stdio::piped());
        // Its own process group: a Ctrl-C reaches the host, which ends the
        // run in order, not the child.
        #[cfg(unix)]
        std::os::unix::process::CommandExt::process_group(&mut command, 0);
        let mut child = command
            .spawn()
            .map_err(|e| format!("cannot start its process: {e}"))?;
        let stderr = Arc::new(Mutex::new(VecDeque::new()));
        if let Some(pipe) = child.stderr.take() {
            let (kept, label) = (Arc::clone(&stderr), label.to_owned());
            std::thread::spawn(move || {
                for line in std::io::BufReader::new(pipe).lines().map_while(Result::ok) {
                    eprintln!("[{label}] {line}");
                    let mut kept = kept.lock().unwrap_or_else(|e| e.into_inner());
                    if kept.len() == STDERR_LINES {
                        kept.pop_front();
                    }
                    kept.push_back(line);
                }
            });
        }
        Ok(PluginProcess {
            child,
            channel,
            scratch: Vec::new(),
            stderr,
        })
    }

    /// Sends `message` and serves the child's host calls on `host` until
    /// it is done (without a host, as for `cleanup`, a host call is a
    /// malformed message); past `deadline` plus [`GRACE`] the child is
    /// killed. An error says how the child ended.
    pub fn exchange(
        &mut self,
        message: &Message,
        mut host: Option<&mut dyn HostApi>,
        deadline: Instant,
    ) -> Result<Done, String> {
        let mut w = Writer::new(self.channel.buffer());
        message.write(&mut w);
        let len = w.len();
        let started = Instant::now();
        self.channel.send(len);
        loop {
            let child = &mut self.child;
            let waited = self.channel.wait(Duration::from_millis(20), || {
                watch(child, started, deadline)
            });
            if let Err(gone) = waited {
                return Err(self.describe(gone));
            }
            self.scratch.clear();
            self.scratch.extend_from_slice(self.channel.received());
            let mut r = Reader::new(&self.scratch);
            let served = match r.get::<u32>() {
                Ok(protocol::DONE) => {
                    return message.read_done(&mut r).map_err(|_| self.malformed());
                }
                Ok(protocol::CALL) => {
                    let call = r.get::<u32>().ok().and_then(calls::Call::from_wire);
                    let (Some(call), Some(host)) = (call, host.as_deref_mut()) else {
                        return Err(self.malformed());
                    };
                    let mut w = Writer::new(self.channel.buffer());
                    w.put(&protocol::REPLY);
                    let served = calls::serve(host, call, &mut r, &mut w);
                    let overflowed = w.overflowed;
                    let len = w.len();
                    if served.is_err() {
                        return Err(self.malformed());
                    }
                    if overflowed {
                        // Every call whose reply can be large answers a
                        // result: its error takes the reply's place.
                        let mut w = Writer::new(self.channel.buffer());
                        let refused: abi_stable::std_types::RResult<(), abi::HostError> =
                            abi_stable::std_types::RErr(abi::HostError {
                                kind: abi::HostErrorKind::SizeMismatch,
                                message: format!(
                                    "the reply to `{call:?}` is larger than a plugin process's channel ({} MiB)",
                                    channel::CAPACITY >> 20
                                )
                                .into(),
                            });
                        w.put(&protocol::REPLY).put(&refused);
                        w.len()
                    } else {
                        len
                    }
                }
                _ => return Err(self.malformed()),
            };
            self.channel.send(served);
        }
    }

    /// Kills the child after a message it garbled.
    fn malformed(&mut self) -> String {
        let _ = self.child.kill();
        let _ = self.child.wait();
        format!(
            "its process sent a malformed message and was killed{}",
            self.stderr_tail()
        )
    }

    /// How the child ended, with the last lines of its stderr.
    fn describe(&mut self, gone: Gone) -> String {
        // Give the stderr reader a moment to take the last lines.
        std::thread::sleep(Duration::from_millis(50));
        let how = match gone {
            Gone::Exited(status) => format!("its process ended: {}", describe_status(status)),
            Gone::Killed(after) => format!(
                "its process was killed {:.1} s into the message, past its budget and {} s of grace",
                after.as_secs_f64(),
                GRACE.as_secs_f64()
            ),
        };
        format!("{how}{}", self.stderr_tail())
    }

    fn stderr_tail(&self) -> String {
        let kept = self.stderr.lock().unwrap_or_else(|e| e.into_inner());
        if kept.is_empty() {
            String::new()
        } else {
            let lines: Vec<&str> = kept
                .iter()
                .map(|l| l.trim())
                .filter(|l| !l.is_empty())
                .collect();
            format!("; the last lines of its stderr: {}", lines.join(" | "))
        }
    }

    /// Waits (briefly) for the child to exit after `cleanup`, killing it
    /// if it lingers.
    pub fn finish(mut self) {
        let until = Instant::now() + Duration::from_secs(1);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for PluginProcess {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Answers one host call as a plugin process would send it — `message`
/// holds the call's number and arguments — on `host`, the reply written
/// into `reply`: the host side of every call, for fuzzing with arbitrary
/// bytes. Returns whether the message decoded.
pub fn serve_raw(host: &mut dyn HostApi, message: &[u8], reply: &mut [u8]) -> bool {
    let mut r = Reader::new(message);
    let Some(call) = r.get::<u32>().ok().and_then(calls::Call::from_wire) else {
        return false;
    };
    let mut w = Writer::new(reply);
    calls::serve(host, call, &mut r, &mut w).is_ok()
}

/// While the host waits: the child gone, or past `deadline` plus the grace
/// (then it is killed).
fn watch(child: &mut Child, started: Instant, deadline: Instant) -> Result<(), Gone> {
    if let Ok(Some(status)) = child.try_wait() {
        return Err(Gone::Exited(status));
    }
    let limit = deadline.checked_add(GRACE).unwrap_or(deadline);
    let now = Instant::now();
    if now > limit {
        let _ = child.kill();
        let _ = child.wait();
        return Err(Gone::Killed(now.saturating_duration_since(started)));
    }
    Ok(())
}

/// An exit status in words: the exit code, or the signal and what it
/// usually means.
fn describe_status(status: ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(signal) = status.signal() {
            let meaning = match signal {
                libc::SIGSEGV => "SIGSEGV: invalid memory access or stack overflow",
                libc::SIGABRT => "SIGABRT: abort, a failed allocation or a stack overflow",
                libc::SIGBUS => "SIGBUS: bad memory access",
                libc::SIGILL => "SIGILL: illegal instruction",
                libc::SIGFPE => "SIGFPE: arithmetic fault",
                libc::SIGKILL => "SIGKILL: killed, maybe by the out-of-memory killer",
                _ => "a signal",
            };
            return format!("killed by signal {signal} ({meaning})");
        }
    }
    match status.code() {
        Some(code) => format!("it exited with status {code}"),
        None => "it ended".to_owned(),
    }
}
