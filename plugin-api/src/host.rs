//! The host side of loading a plugin library: used by Gantry's host (and by
//! any other program that loads Gantry plugins).
//!
//! abi_stable's own check (`LibHeader::init_root_module`) accepts libraries
//! built against the same or a *newer* patch of this API (their prefix
//! types may have more fields than the host knows). A library built against
//! an *older* patch has fewer fields and fails that check; but since every
//! addition is appended after a `last_prefix_field` marker, such a library
//! is still usable: [`init_plugin_module`] verifies that its layout is a
//! prefix of the host's (the same check with the roles swapped) and then
//! accepts it. The host then sees the fields the library lacks as absent:
//! root-module functions read as `None`, trait-object methods fall back to
//! their default bodies.

use abi_stable::StableAbi;
use abi_stable::abi_stability::abi_checking::check_layout_compatibility;
use abi_stable::library::{LibHeader, LibraryError, RootModuleError};

use crate::abi::PluginModuleRef;

/// Whether the library was built against an older patch of this API (its
/// layout a strict prefix of the host's), by abi_stable's side-effect-free
/// check.
///
/// A host loading several libraries must initialise these *after* the
/// others: abi_stable keeps the layouts it has seen in process-wide state,
/// and an older library's recorded first makes it refuse every newer one
/// after it (regression test: `an_older_plugin_loaded_first_does_not_keep_
/// newer_ones_out` in tests/tests/out_of_tree.rs).
pub fn built_against_older_patch(header: &'static LibHeader) -> bool {
    let ours = <PluginModuleRef as StableAbi>::LAYOUT;
    header.layout().is_some_and(|library| {
        check_layout_compatibility(ours, library).is_err()
            && check_layout_compatibility(library, ours).is_ok()
    })
}

/// Initialises the root module of a loaded plugin library, accepting
/// libraries built against this API version or another patch of the same
/// minor version (older or newer), and refusing any other layout.
pub fn init_plugin_module(header: &'static LibHeader) -> Result<PluginModuleRef, LibraryError> {
    if built_against_older_patch(header) {
        // SAFETY: the library's root-module layout was just checked to be
        // a prefix of ours: every field it has matches ours, and the
        // fields it lacks are suffix fields, read through abi_stable's
        // field-accessibility metadata (as `None` or a default body).
        return unsafe { header.unchecked_layout::<PluginModuleRef>() }
            .map_err(RootModuleError::into_library_error::<PluginModuleRef>);
    }
    header.init_root_module::<PluginModuleRef>()
}
