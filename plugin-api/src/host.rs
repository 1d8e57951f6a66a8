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

/// Initialises the root module of a loaded plugin library, accepting
/// libraries built against this API version or another patch of the same
/// minor version (older or newer), and refusing any other layout.
pub fn init_plugin_module(header: &'static LibHeader) -> Result<PluginModuleRef, LibraryError> {
    match header.init_root_module::<PluginModuleRef>() {
        Err(LibraryError::AbiInstability(report)) => {
            let older = header.layout().is_some_and(|library| {
                check_layout_compatibility(library, <PluginModuleRef as StableAbi>::LAYOUT).is_ok()
            });
            if !older {
                return Err(LibraryError::AbiInstability(report));
            }
            // SAFETY: the library's root-module layout was just checked to be
            // a prefix of ours: every field it has matches ours, and the
            // fields it lacks are suffix fields, read through abi_stable's
            // field-accessibility metadata (as `None` or a default body).
            unsafe { header.unchecked_layout::<PluginModuleRef>() }
                .map_err(RootModuleError::into_library_error::<PluginModuleRef>)
        }
        other => other,
    }
}
