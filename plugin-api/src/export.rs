//! The glue `export_plugin!` generates: the root module, the adapter from
//! the safe [`Plugin`] trait to the ABI, panic containment and log routing.
//!
//! Nothing here is meant to be called by hand; it is public only so that the
//! macro can reach it from the plugin's crate.

use std::any::Any;
use std::cell::{Cell, RefCell};
use std::panic::{self, AssertUnwindSafe};
use std::sync::{Once, OnceLock};

use abi_stable::{
    prefix_type::PrefixTypeTrait,
    sabi_trait::TD_Opaque,
    std_types::{RErr, ROk, RResult, RStr, RString},
};

use crate::abi::{
    Budget, HostRef, InstanceConfig, LogLevel, LogSink, PlanOutcome, PluginInfo, PluginInstance,
    PluginInstanceBox, PluginModule, PluginModuleRef,
};
use crate::sdk::{CreateContext, Host, Parameters, Plugin, PluginError};

pub use abi_stable;

/// The plugin crate's version, supplied by `export_plugin!` from the plugin
/// crate's own `CARGO_PKG_VERSION`.
pub trait PluginVersion {
    /// The plugin's version string.
    const VERSION: &'static str;
}

/// Builds the root module for plugin type `P`.
pub fn root_module<P: Plugin + PluginVersion>() -> PluginModuleRef {
    PluginModule {
        info: info::<P>,
        set_log_sink,
        create: create::<P>,
    }
    .leak_into_prefix()
}

thread_local! {
    /// Depth of guarded calls on this thread; panics inside are captured.
    static GUARD_DEPTH: Cell<u32> = const { Cell::new(0) };
    /// Message and location of the last captured panic.
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Installs (once per plugin library) a panic hook that records panics
/// raised inside guarded calls instead of printing them, and leaves panics
/// elsewhere (say, in a thread the plugin spawned) to the previous hook.
fn install_panic_hook() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if GUARD_DEPTH.with(Cell::get) > 0 {
                let location = info
                    .location()
                    .map(|l| format!(" at {}:{}:{}", l.file(), l.line(), l.column()))
                    .unwrap_or_default();
                let text = format!("{}{location}", payload_text(info.payload()));
                LAST_PANIC.with(|p| *p.borrow_mut() = Some(text));
            } else {
                previous(info);
            }
        }));
    });
}

fn payload_text(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic with a non-string payload".to_owned()
    }
}

/// How a guarded call failed.
struct Failure {
    /// True for a panic (the plugin's state may be broken), false for an
    /// error the plugin returned.
    panicked: bool,
    /// The message naming the plugin, the instance and the lifecycle message.
    text: RString,
}

/// Runs `body`, turning an error or a panic into a [`Failure`] naming the
/// plugin, the instance and the message it happened in.
fn guard<T>(
    who: &str,
    message: &str,
    body: impl FnOnce() -> Result<T, PluginError>,
) -> Result<T, Failure> {
    install_panic_hook();
    GUARD_DEPTH.with(|d| d.set(d.get() + 1));
    let result = panic::catch_unwind(AssertUnwindSafe(body));
    GUARD_DEPTH.with(|d| d.set(d.get() - 1));
    match result {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(error)) => Err(Failure {
            panicked: false,
            text: format!("{who} failed in `{message}`: {error}").into(),
        }),
        Err(payload) => {
            let text = LAST_PANIC
                .with(|p| p.borrow_mut().take())
                .unwrap_or_else(|| payload_text(&*payload));
            Err(Failure {
                panicked: true,
                text: format!("{who} panicked in `{message}`: {text}").into(),
            })
        }
    }
}

/// Converts a guarded result into the ABI's result type.
fn to_abi<T>(result: Result<T, Failure>) -> RResult<T, RString> {
    match result {
        Ok(value) => ROk(value),
        Err(failure) => RErr(failure.text),
    }
}

extern "C" fn info<P: Plugin + PluginVersion>() -> RResult<PluginInfo, RString> {
    to_abi(guard("plugin", "info", || {
        let manifest = P::manifest();
        Ok(PluginInfo {
            name: manifest.name.into(),
            version: P::VERSION.into(),
            api_version: crate::API_VERSION.into(),
            description: manifest.description.into(),
            parameters: manifest.parameters.into(),
            default_priority: manifest.default_priority,
            min_robots: manifest.robots.0,
            max_robots: manifest.robots.1,
        })
    }))
}

static LOG_SINK: OnceLock<LogSink> = OnceLock::new();

/// Forwards the plugin's `log` records to the host's sink.
struct HostLogger;

impl log::Log for HostLogger {
    fn enabled(&self, metadata: &log::Metadata<'_>) -> bool {
        LOG_SINK.get().is_some_and(|sink| {
            LogLevel::from_filter(metadata.level().to_level_filter()) <= sink.max_level
        })
    }

    fn log(&self, record: &log::Record<'_>) {
        if let Some(sink) = LOG_SINK.get() {
            let level = LogLevel::from_filter(record.level().to_level_filter());
            if level <= sink.max_level {
                let text = record.args().to_string();
                (sink.log)(
                    level,
                    RStr::from_str(record.target()),
                    RStr::from_str(&text),
                );
            }
        }
    }

    fn flush(&self) {}
}

extern "C" fn set_log_sink(sink: LogSink) {
    let _ = guard("plugin", "set_log_sink", || {
        if LOG_SINK.set(sink).is_ok() {
            static LOGGER: HostLogger = HostLogger;
            // Fails only if the plugin installed a logger of its own; keep it.
            let _ = log::set_logger(&LOGGER);
            log::set_max_level(sink.max_level.to_filter());
        }
        Ok(())
    });
}

extern "C" fn create<P: Plugin + PluginVersion>(
    config: InstanceConfig,
) -> RResult<PluginInstanceBox, RString> {
    let who = format!(
        "plugin `{}` (instance `{}`)",
        guard("plugin", "manifest", || Ok(P::manifest().name)).unwrap_or_default(),
        config.instance_name
    );
    let context = CreateContext {
        instance_name: config.instance_name.to_string(),
        seed: config.seed,
        parameters: Parameters::from_abi(&config.parameters),
    };
    to_abi(guard(&who, "create", || P::create(&context)).map(|plugin| {
        let adapter = Adapter {
            plugin: Some(plugin),
            who,
        };
        PluginInstanceBox::from_value(adapter, TD_Opaque)
    }))
}

/// Adapts a safe [`Plugin`] to the ABI's [`PluginInstance`].
struct Adapter<P> {
    /// `None` after cleanup or a panic: the instance takes no more messages.
    plugin: Option<P>,
    /// "plugin `x` (instance `y`)", for error messages.
    who: String,
}

impl<P: Plugin> Adapter<P> {
    fn call<T>(
        &mut self,
        message: &str,
        body: impl FnOnce(&mut P) -> Result<T, PluginError>,
    ) -> RResult<T, RString> {
        let Some(plugin) = self.plugin.as_mut() else {
            return RErr(format!("{} is disabled", self.who).into());
        };
        let result = guard(&self.who, message, || body(plugin));
        if let Err(Failure { panicked: true, .. }) = &result {
            // A panic may have left the plugin's state broken: never touch it
            // again, not even to run its destructor.
            std::mem::forget(self.plugin.take());
        }
        to_abi(result)
    }
}

impl<P: Plugin> PluginInstance for Adapter<P> {
    fn scene_loaded(&mut self, mut host: HostRef<'_>) -> RResult<(), RString> {
        self.call("scene_loaded", |p| {
            p.scene_loaded(&mut Host::new(&mut host))
        })
    }

    fn start(&mut self, mut host: HostRef<'_>, _budget: Budget) -> RResult<PlanOutcome, RString> {
        self.call("start", |p| p.start(&mut Host::new(&mut host)))
            .map(|outcome| PlanOutcome {
                status: outcome.status,
                message: outcome.message.into(),
            })
    }

    fn step(&mut self, mut host: HostRef<'_>) -> RResult<(), RString> {
        self.call("step", |p| p.step(&mut Host::new(&mut host)))
    }

    fn end(&mut self, mut host: HostRef<'_>) -> RResult<RString, RString> {
        self.call("end", |p| {
            let report = p.end(&mut Host::new(&mut host))?;
            Ok(serde_json::Value::Object(report).to_string().into())
        })
    }

    fn cleanup(&mut self) -> RResult<(), RString> {
        let cleaned = self.call("cleanup", |p| p.cleanup());
        let Some(plugin) = self.plugin.take() else {
            return cleaned;
        };
        let dropped = to_abi(guard(&self.who, "drop", || {
            drop(plugin);
            Ok(())
        }));
        cleaned.and_then(|()| dropped)
    }
}

impl<P> Drop for Adapter<P> {
    fn drop(&mut self) {
        // The host always sends `cleanup` first; if it did not, leak rather
        // than run a destructor that could unwind across the ABI.
        std::mem::forget(self.plugin.take());
    }
}
