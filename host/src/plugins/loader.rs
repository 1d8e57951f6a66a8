//! Finding and loading plugin libraries at start-up.
//!
//! Every file matching the platform's library pattern (`lib*.so`,
//! `lib*.dylib`, `*.dll`) in the plugin directories is opened by absolute
//! path, checked by abi_stable (`lib_header_from_path` + `init_root_module`,
//! which, unlike `RootModule::load_from_file`, keeps no per-type cache and so
//! loads any number of plugins), and asked for its [`PluginInfo`]. A library
//! that fails is recorded with the reason and skipped; the others load.
//! Libraries are never unloaded.

use std::path::{Path, PathBuf};

use abi_stable::library::{LibHeader, LibraryError, lib_header_from_path};
use abi_stable::std_types::RStr;
use gantry_plugin_api::abi::{
    LogLevel, LogSink, ParamSpec, ParamValue, PluginInfo, PluginModuleRef,
};
use gantry_plugin_api::host::{built_against_older_patch, init_plugin_module};

/// The environment variable listing extra plugin directories
/// (separated like `PATH`).
pub const PLUGIN_PATH_ENV: &str = "GANTRY_PLUGIN_PATH";

/// A plugin library that loaded.
#[derive(Clone)]
pub struct LoadedPlugin {
    /// Absolute path of the library.
    pub path: PathBuf,
    /// What the plugin declared.
    pub info: PluginInfo,
    /// Its root module.
    pub module: PluginModuleRef,
}

impl LoadedPlugin {
    /// The plugin's declared name.
    pub fn name(&self) -> &str {
        self.info.name.as_str()
    }

    /// The plugin's declared parameters.
    pub fn parameters(&self) -> &[ParamSpec] {
        self.info.parameters.as_slice()
    }
}

/// A library that did not load, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadFailure {
    /// Absolute path of the file.
    pub path: PathBuf,
    /// The plugin's name, when it got as far as declaring one.
    pub name: Option<String>,
    /// The API version it was built against, when known.
    pub api_version: Option<String>,
    /// One paragraph: what was expected and what was found.
    pub reason: String,
}

/// Every plugin library found in the plugin directories.
#[derive(Clone, Default)]
pub struct PluginRegistry {
    /// The directories scanned, in order.
    pub dirs: Vec<PathBuf>,
    /// Libraries that loaded, in scan order (directory order, then file name).
    pub loaded: Vec<LoadedPlugin>,
    /// Files that did not load.
    pub failures: Vec<LoadFailure>,
}

impl PluginRegistry {
    /// Scans `dirs` and loads every library found.
    pub fn scan(dirs: &[PathBuf]) -> Self {
        let mut registry = PluginRegistry {
            dirs: dirs.to_vec(),
            ..Default::default()
        };
        // Libraries built against an older patch of the API are
        // initialised last (see `built_against_older_patch`); they are
        // listed, and win name clashes, in scan order all the same.
        let files = library_files(dirs);
        let headers: Vec<_> = files.iter().map(|file| open_library(file)).collect();
        let mut order: Vec<usize> = (0..files.len()).collect();
        order.sort_by_key(|&i| {
            headers[i]
                .as_ref()
                .is_ok_and(|h| built_against_older_patch(h))
        });
        let mut results: Vec<Option<Result<LoadedPlugin, LoadFailure>>> =
            files.iter().map(|_| None).collect();
        for i in order {
            results[i] = Some(match &headers[i] {
                Ok(header) => init_library(&files[i], header),
                Err(failure) => Err(failure.clone()),
            });
        }
        for (file, result) in files.into_iter().zip(results.into_iter().flatten()) {
            match result {
                Ok(plugin) => match registry.find(plugin.name()) {
                    Some(first) => registry.failures.push(LoadFailure {
                        path: file,
                        name: Some(plugin.name().to_owned()),
                        api_version: Some(plugin.info.api_version.to_string()),
                        reason: format!(
                            "a plugin named `{}` was already loaded from {}; this copy is skipped",
                            plugin.name(),
                            first.path.display()
                        ),
                    }),
                    None => registry.loaded.push(plugin),
                },
                Err(failure) => registry.failures.push(failure),
            }
        }
        for failure in &registry.failures {
            log::warn!("skipping {}: {}", failure.path.display(), failure.reason);
        }
        registry
    }

    /// The scanned directories, comma-separated, for messages.
    pub fn dirs_text(&self) -> String {
        let dirs: Vec<String> = self.dirs.iter().map(|d| d.display().to_string()).collect();
        dirs.join(", ")
    }

    /// The loaded plugin with this name.
    pub fn find(&self, name: &str) -> Option<&LoadedPlugin> {
        self.loaded.iter().find(|p| p.name() == name)
    }
}

/// The plugin directories: those given on the command line, then those in
/// `GANTRY_PLUGIN_PATH`, then the folder of the running executable and its
/// `plugins/` subfolder. A missing folder the user named is warned about;
/// missing default folders are silently dropped; duplicates are kept once.
pub fn plugin_dirs(from_command_line: &[PathBuf]) -> Vec<PathBuf> {
    let mut named: Vec<PathBuf> = from_command_line.to_vec();
    if let Some(value) = std::env::var_os(PLUGIN_PATH_ENV) {
        named.extend(std::env::split_paths(&value).filter(|p| !p.as_os_str().is_empty()));
    }
    let mut defaults = Vec::new();
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        defaults.push(exe_dir.join("plugins"));
        defaults.push(exe_dir);
    }
    let mut dirs: Vec<PathBuf> = Vec::new();
    let candidates = named
        .iter()
        .map(|d| (d, true))
        .chain(defaults.iter().map(|d| (d, false)));
    for (dir, named_by_user) in candidates {
        match dir.canonicalize() {
            Ok(absolute) if absolute.is_dir() && !dirs.contains(&absolute) => dirs.push(absolute),
            Ok(absolute) if absolute.is_dir() => {}
            _ if named_by_user => log::warn!("plugin directory {} does not exist", dir.display()),
            _ => {}
        }
    }
    dirs
}

/// Whether a file name matches the platform's dynamic-library pattern.
fn is_library_name(name: &str) -> bool {
    use std::env::consts::{DLL_PREFIX, DLL_SUFFIX};
    name.starts_with(DLL_PREFIX)
        && name.ends_with(DLL_SUFFIX)
        && name.len() > DLL_PREFIX.len() + DLL_SUFFIX.len()
}

/// Library files in `dirs`, absolute, sorted by name within each folder.
fn library_files(dirs: &[PathBuf]) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        let mut here: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| {
                p.is_file()
                    && p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(is_library_name)
            })
            .filter_map(|p| p.canonicalize().ok())
            .collect();
        here.sort();
        for file in here {
            if !files.contains(&file) {
                files.push(file);
            }
        }
    }
    files
}

/// Opens one library by absolute path and reads its plugin info.
pub fn load_library(path: &Path) -> Result<LoadedPlugin, LoadFailure> {
    init_library(path, open_library(path)?)
}

/// A failure of the library at `path`, with no name or version known.
fn failure(path: &Path, reason: String) -> LoadFailure {
    LoadFailure {
        path: path.to_path_buf(),
        name: None,
        api_version: None,
        reason,
    }
}

/// Opens one library (every symbol bound) and finds its abi_stable header.
fn open_library(path: &Path) -> Result<&'static LibHeader, LoadFailure> {
    super::elf::check_extents(path).map_err(|reason| failure(path, reason))?;
    bind_now(path).map_err(|reason| failure(path, reason))?;
    lib_header_from_path(path).map_err(|e| failure(path, describe(&e)))
}

/// Checks an opened library's layout, initialises it and reads its plugin
/// info.
fn init_library(path: &Path, header: &'static LibHeader) -> Result<LoadedPlugin, LoadFailure> {
    let fail = |reason: String| failure(path, reason);
    let module = init_plugin_module(header).map_err(|e| {
        let mut failure = fail(describe(&e));
        failure.api_version = built_against(&e);
        failure
    })?;
    let info = (module.info())()
        .into_result()
        .map_err(|e| fail(e.into_string()))?;
    check_info(&info).map_err(|reason| LoadFailure {
        name: Some(info.name.to_string()),
        api_version: Some(info.api_version.to_string()),
        ..fail(reason)
    })?;
    (module.set_log_sink())(LogSink {
        log: plugin_log,
        max_level: LogLevel::from_filter(log::max_level()),
    });
    Ok(LoadedPlugin {
        path: path.to_path_buf(),
        info,
        module,
    })
}

/// Checks what a plugin declares: a usable name, unique parameter names,
/// defaults of the declared type inside the declared ranges.
fn check_info(info: &PluginInfo) -> Result<(), String> {
    let name = info.name.as_str();
    if name.is_empty() || name.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return Err(format!(
            "declares the plugin name {name:?}, which is empty or holds spaces"
        ));
    }
    if info.min_robots > info.max_robots {
        return Err(format!(
            "plugin `{name}` declares it drives at least {} and at most {} robots",
            info.min_robots, info.max_robots
        ));
    }
    for (i, spec) in info.parameters.iter().enumerate() {
        let pname = spec.name.as_str();
        if info.parameters[..i].iter().any(|p| p.name == spec.name) {
            return Err(format!(
                "plugin `{name}` declares parameter `{pname}` twice"
            ));
        }
        let range = |x: f64| spec.min <= x && x <= spec.max;
        let ok = match &spec.default {
            ParamValue::Number(x) => range(*x),
            ParamValue::Integer(i) => range(*i as f64),
            ParamValue::Numbers(v) => v.iter().all(|x| range(*x)),
            ParamValue::Bool(_) | ParamValue::Text(_) => true,
        };
        if !ok || spec.min.is_nan() || spec.max.is_nan() {
            return Err(format!(
                "plugin `{name}` declares parameter `{pname}` with default {:?} outside its range [{}, {}]",
                spec.default, spec.min, spec.max
            ));
        }
    }
    Ok(())
}

/// Opens the library with every symbol bound now, so that a library with an
/// unresolved symbol is refused here instead of aborting the host at its
/// first call. The handle is leaked: libraries are never unloaded, and
/// abi_stable's own open of the same path then reuses it.
fn bind_now(path: &Path) -> Result<(), String> {
    #[cfg(unix)]
    let opened = {
        use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
        // SAFETY: loading runs the library's initialisers; plugin libraries
        // are trusted code the user chose to put in a plugin directory.
        unsafe { Library::open(Some(path), RTLD_NOW | RTLD_LOCAL) }.map(libloading::Library::from)
    };
    #[cfg(not(unix))]
    // SAFETY: as above.
    let opened = unsafe { libloading::Library::new(path) };
    match opened {
        Ok(library) => {
            std::mem::forget(library);
            Ok(())
        }
        Err(e) => Err(format!("cannot be opened as a dynamic library: {e}")),
    }
}

/// A short, readable account of an abi_stable loading error.
fn describe(error: &LibraryError) -> String {
    match error {
        LibraryError::OpenError { err, .. } => {
            format!("cannot be opened as a dynamic library: {err}")
        }
        LibraryError::GetSymbolError { .. } => {
            "is not a Gantry plugin: it exports no abi_stable root module \
             (a plugin crate must call `gantry_plugin_api::export_plugin!`)"
                .to_owned()
        }
        LibraryError::IncompatibleVersionNumber {
            expected_version,
            actual_version,
            ..
        } => format!(
            "was built against gantry-plugin-api {actual_version}, but this host expects a version compatible \
             with {expected_version}; rebuild the plugin against gantry-plugin-api {expected_version}"
        ),
        LibraryError::AbiInstability(_) if built_against(error).is_some() => format!(
            "was built against gantry-plugin-api {}, but this host expects a version compatible with {}; \
             rebuild the plugin against gantry-plugin-api {1}",
            built_against(error).unwrap_or_default(),
            gantry_plugin_api::API_VERSION
        ),
        LibraryError::AbiInstability(report) => {
            let text = report.to_string();
            let tail = last_lines(&text, 6);
            format!(
                "was built against an incompatible gantry-plugin-api (the ABI layouts differ); rebuild it \
                 against this host's gantry-plugin-api {}. abi_stable's report ends with: {tail}",
                gantry_plugin_api::API_VERSION
            )
        }
        other => last_lines(&other.to_string(), 6),
    }
}

/// The gantry-plugin-api version a refused library was built against, when
/// abi_stable's error says (a version-number mismatch, or a layout report
/// whose cause is "incompatible package versions ... Found: X").
fn built_against(error: &LibraryError) -> Option<String> {
    match error {
        LibraryError::IncompatibleVersionNumber { actual_version, .. } => {
            Some(actual_version.to_string())
        }
        LibraryError::AbiInstability(report) => {
            let text = report.to_string();
            let (_, after) = text.split_once("incompatible package versions")?;
            let (_, found) = after.split_once("Found:")?;
            found.split_whitespace().next().map(str::to_owned)
        }
        _ => None,
    }
}

/// The last `n` non-empty lines of `text`, trimmed and joined by " | ".
fn last_lines(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    lines[lines.len().saturating_sub(n)..].join(" | ")
}

/// The sink plugins' `log` records arrive at; they go to the host's logger
/// under the plugin's own target (its module path).
extern "C" fn plugin_log(level: LogLevel, target: RStr<'_>, message: RStr<'_>) {
    let Some(level) = level.to_filter().to_level() else {
        return;
    };
    log::logger().log(
        &log::Record::builder()
            .level(level)
            .target(target.as_str())
            .args(format_args!("{}", message.as_str()))
            .build(),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(name: &str, params: Vec<ParamSpec>) -> PluginInfo {
        PluginInfo {
            name: name.into(),
            version: "1.0.0".into(),
            api_version: gantry_plugin_api::API_VERSION.into(),
            description: "".into(),
            parameters: params.into(),
            default_priority: 0,
            min_robots: 0,
            max_robots: u32::MAX,
        }
    }

    fn number(name: &str, default: f64) -> ParamSpec {
        ParamSpec {
            name: name.into(),
            doc: "".into(),
            default: ParamValue::Number(default),
            min: 0.0,
            max: 1.0,
        }
    }

    #[test]
    fn declarations_are_checked_at_load() {
        assert!(check_info(&info("ok", vec![number("a", 0.5)])).is_ok());
        assert!(
            check_info(&info("", vec![]))
                .unwrap_err()
                .contains("empty or holds spaces")
        );
        assert!(check_info(&info("two words", vec![])).is_err());
        let twice = info("p", vec![number("a", 0.5), number("a", 0.5)]);
        assert!(
            check_info(&twice)
                .unwrap_err()
                .contains("parameter `a` twice")
        );
        let outside = info("p", vec![number("a", 2.0)]);
        assert!(
            check_info(&outside)
                .unwrap_err()
                .contains("outside its range [0, 1]")
        );
    }

    #[test]
    fn only_platform_library_names_are_scanned() {
        use std::env::consts::{DLL_PREFIX, DLL_SUFFIX};
        assert!(is_library_name(&format!("{DLL_PREFIX}planner{DLL_SUFFIX}")));
        assert!(!is_library_name(&format!("{DLL_PREFIX}{DLL_SUFFIX}")));
        assert!(!is_library_name("planner.txt"));
    }

    #[test]
    fn long_reports_are_cut_to_their_last_lines() {
        let text = (1..=100)
            .map(|i| format!("line {i}\n\n"))
            .collect::<String>();
        assert_eq!(last_lines(&text, 3), "line 98 | line 99 | line 100");
    }
}
