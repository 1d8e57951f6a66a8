//! The plugin child process (`gantry plugin-process`): loads the plugin
//! library, answers the host's lifecycle messages with it, and sends the
//! plugin's host calls back to the host through [`ProxyHost`].

use std::cell::RefCell;
use std::path::Path;
use std::time::Duration;

use abi_stable::sabi_trait::TD_Opaque;
use abi_stable::sabi_types::RMut;
use abi_stable::std_types::{RErr, ROk, RString};
use gantry_plugin_api::abi::{Budget, HostApi_TO, InstanceConfig, PluginInstanceBox};

use super::calls::Call;
use super::channel::Channel;
use super::protocol::{self, Message};
use super::wire::{Malformed, Reader, Writer};

/// The plugin's view of the host, in the child: every call goes to the
/// host and waits for its answer.
pub struct ProxyHost<'a> {
    channel: &'a RefCell<Channel>,
}

/// Ends the child: the host sees it gone and reports `why` (from stderr).
fn die(why: &str) -> ! {
    eprintln!("gantry plugin process: {why}");
    std::process::exit(protocol::CHILD_FAILED);
}

/// Waits for the host's turn to end, leaving when the host is gone.
fn wait_for_host(channel: &Channel, host: libc::pid_t) {
    let alive = || {
        // SAFETY: getppid has no preconditions.
        if unsafe { libc::getppid() } == host {
            Ok(())
        } else {
            Err(())
        }
    };
    if channel.wait(Duration::from_millis(100), alive).is_err() {
        // The host is gone: nobody is left to answer.
        std::process::exit(protocol::CHILD_FAILED);
    }
}

impl ProxyHost<'_> {
    /// Sends host call `call` with the arguments `args` writes and waits
    /// for the host's reply (read with [`ProxyHost::reply`]).
    pub(super) fn request(&self, call: Call, args: impl FnOnce(&mut Writer<'_>)) {
        let mut channel = self.channel.borrow_mut();
        let mut w = Writer::new(channel.buffer());
        w.put(&protocol::CALL).put(&(call as u32));
        args(&mut w);
        if w.overflowed {
            die(&format!(
                "the arguments of `{call:?}` do not fit the channel"
            ));
        }
        let len = w.len();
        channel.send(len);
        wait_for_host(&channel, host_pid());
    }

    /// Reads the reply to the last request with `read`.
    pub(super) fn reply<R>(&self, read: impl FnOnce(&mut Reader<'_>) -> Result<R, Malformed>) -> R {
        let channel = self.channel.borrow();
        let mut r = Reader::new(channel.received());
        if r.get::<u32>().ok() != Some(protocol::REPLY) {
            die("a host call got no reply");
        }
        read(&mut r).unwrap_or_else(|_| die("a malformed reply to a host call"))
    }
}

/// The host's process id, read once at start.
fn host_pid() -> libc::pid_t {
    static HOST: std::sync::OnceLock<libc::pid_t> = std::sync::OnceLock::new();
    // SAFETY: getppid has no preconditions.
    *HOST.get_or_init(|| unsafe { libc::getppid() })
}

/// Runs the child: `library` is the plugin, `fd` the shared memory the host
/// created. Returns the exit code.
pub fn run(library: &Path, fd: i32) -> i32 {
    host_pid();
    // Dies with the host, even while a plugin never returns to look.
    #[cfg(target_os = "linux")]
    // SAFETY: prctl with PR_SET_PDEATHSIG takes a signal number only.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
    }
    let plugin = match super::super::loader::load_library(library) {
        Ok(plugin) => plugin,
        Err(failure) => die(&format!("{}: {}", library.display(), failure.reason)),
    };
    let channel = match Channel::open(fd) {
        Ok(channel) => RefCell::new(channel),
        Err(error) => die(&format!("cannot map the host's channel: {error}")),
    };
    let mut object: Option<PluginInstanceBox> = None;
    loop {
        wait_for_host(&channel.borrow(), host_pid());
        let message = {
            let channel = channel.borrow();
            let mut r = Reader::new(channel.received());
            Message::read(&mut r).unwrap_or_else(|_| die("a malformed message from the host"))
        };
        let mut proxy = ProxyHost { channel: &channel };
        let host = HostApi_TO::from_ptr(RMut::new(&mut proxy), TD_Opaque);
        let done = match (&message, object.as_mut()) {
            (
                Message::Create {
                    name,
                    seed,
                    parameters,
                },
                _,
            ) => {
                let created = (plugin.module.create())(InstanceConfig {
                    instance_name: name.as_str().into(),
                    seed: *seed,
                    parameters: parameters.to_vec().into(),
                });
                match created {
                    ROk(instance) => {
                        object = Some(instance);
                        protocol::Done::Unit(ROk(()))
                    }
                    RErr(error) => protocol::Done::Unit(RErr(error)),
                }
            }
            (_, None) => {
                protocol::Done::Unit(RErr(RString::from("the plugin instance was never created")))
            }
            (Message::SceneLoaded, Some(o)) => protocol::Done::Unit(o.scene_loaded(host)),
            (Message::Start { budget }, Some(o)) => {
                protocol::Done::Outcome(o.start(host, Budget { seconds: *budget }))
            }
            (Message::Step, Some(o)) => protocol::Done::Unit(o.step(host)),
            (Message::End, Some(o)) => protocol::Done::Report(o.end(host)),
            (Message::Cleanup, Some(o)) => protocol::Done::Unit(o.cleanup()),
        };
        let mut channel = channel.borrow_mut();
        let mut w = Writer::new(channel.buffer());
        w.put(&protocol::DONE);
        done.put(&mut w);
        let len = w.len();
        channel.send(len);
        if message == Message::Cleanup {
            return 0;
        }
    }
}

/// What a lifecycle message returned, as the child sends it.
impl protocol::Done {
    fn put(&self, w: &mut Writer<'_>) {
        match self {
            protocol::Done::Unit(result) => w.put(result),
            protocol::Done::Outcome(result) => w.put(result),
            protocol::Done::Report(result) => w.put(result),
        };
    }
}
