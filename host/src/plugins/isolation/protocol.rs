//! What travels between the host and a plugin child: the host sends a
//! lifecycle message (or the reply to a host call); the child answers with
//! the message's result (or a host call of its own).

use abi_stable::std_types::{RResult, RString};
use gantry_plugin_api::abi::{Param, PlanOutcome};

use super::wire::{Malformed, Reader, Writer};

/// Child → host: the message is done; its result follows.
pub const DONE: u32 = 0;
/// Child → host: a host call follows (its number, then its arguments).
pub const CALL: u32 = 1;
/// Host → child: a lifecycle message follows.
pub const MESSAGE: u32 = 2;
/// Host → child: the reply to the last host call follows.
pub const REPLY: u32 = 3;

/// The exit code of a child that gave up (its stderr says why).
pub const CHILD_FAILED: i32 = 70;

/// A lifecycle message, host → child.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// Create the instance.
    Create {
        /// The controller's name.
        name: String,
        /// Its seed.
        seed: u64,
        /// Its parameters.
        parameters: Vec<Param>,
    },
    /// `scene_loaded`.
    SceneLoaded,
    /// `start`, with its budget in seconds.
    Start {
        /// Seconds.
        budget: f64,
    },
    /// `step`.
    Step,
    /// `end`.
    End,
    /// `cleanup`; the child exits after it.
    Cleanup,
}

impl Message {
    /// Writes the message, after its `MESSAGE` tag.
    pub fn write(&self, w: &mut Writer<'_>) {
        w.put(&MESSAGE);
        match self {
            Message::Create {
                name,
                seed,
                parameters,
            } => w.put(&0u32).put(name).put(seed).put(parameters),
            Message::SceneLoaded => w.put(&1u32),
            Message::Start { budget } => w.put(&2u32).put(budget),
            Message::Step => w.put(&3u32),
            Message::End => w.put(&4u32),
            Message::Cleanup => w.put(&5u32),
        };
    }

    /// Reads a message and its tag.
    pub fn read(r: &mut Reader<'_>) -> Result<Self, Malformed> {
        if r.get::<u32>()? != MESSAGE {
            return Err(Malformed);
        }
        Ok(match r.get::<u32>()? {
            0 => Message::Create {
                name: r.get()?,
                seed: r.get()?,
                parameters: r.get()?,
            },
            1 => Message::SceneLoaded,
            2 => Message::Start { budget: r.get()? },
            3 => Message::Step,
            4 => Message::End,
            5 => Message::Cleanup,
            _ => return Err(Malformed),
        })
    }

    /// What its result is.
    pub fn read_done(&self, r: &mut Reader<'_>) -> Result<Done, Malformed> {
        Ok(match self {
            Message::Start { .. } => Done::Outcome(r.get()?),
            Message::End => Done::Report(r.get()?),
            _ => Done::Unit(r.get()?),
        })
    }
}

/// A lifecycle message's result, child → host.
#[derive(Debug, Clone, PartialEq)]
pub enum Done {
    /// `create`, `scene_loaded`, `step`, `cleanup`.
    Unit(RResult<(), RString>),
    /// `start`.
    Outcome(RResult<PlanOutcome, RString>),
    /// `end`: the plugin's report.
    Report(RResult<RString, RString>),
}

impl Done {
    /// The plugin's error, if the message failed.
    pub fn error(&self) -> Option<String> {
        match self {
            Done::Unit(RResult::RErr(e))
            | Done::Outcome(RResult::RErr(e))
            | Done::Report(RResult::RErr(e)) => Some(e.to_string()),
            _ => None,
        }
    }
}
