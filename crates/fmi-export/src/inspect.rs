//! Read access to the insides of an instance or an FMU state behind the importer's opaque
//! pointers, for a test kit that checks what a call left behind (feature `inspect`; the FMUs
//! never enable it). This is the one place outside [`crate::ffi`] that turns those pointers back
//! into the layer's types, and it checks the block's header before it hands out a reference.

use crate::instance::{Instance, Model, Snapshot};
use crate::types::{Fmi2Component, Fmi2FmuState};

/// The live instance of `M` behind `c`; `None` for null, a freed instance or another model's.
///
/// # Safety
/// `c` must be null or a pointer returned by `fmi2Instantiate` of an FMU on this layer and not
/// yet released to the allocator, and no FMI call on it may run while the reference is held.
pub unsafe fn instance<'a, M: Model>(c: Fmi2Component) -> Option<&'a Instance<M>> {
    // SAFETY: caller contract; `from_component` checks the header first.
    unsafe { Instance::<M>::from_component(c) }.map(|i| &*i)
}

/// [`instance`], mutable: for a test that forces a state the model cannot reach by itself.
///
/// # Safety
/// As for [`instance`], and no other reference to the instance may exist while this one is held.
pub unsafe fn instance_mut<'a, M: Model>(c: Fmi2Component) -> Option<&'a mut Instance<M>> {
    // SAFETY: caller contract; `from_component` checks the header first.
    unsafe { Instance::<M>::from_component(c) }
}

/// The live FMU state of `M` behind `s`; `None` for null, a freed state or another model's.
///
/// # Safety
/// `s` must be null or a state made by an FMU on this layer and not yet released, and it may not
/// be freed or overwritten while the reference is held.
pub unsafe fn snapshot<'a, M: Model>(s: Fmi2FmuState) -> Option<&'a Snapshot<M>> {
    // SAFETY: caller contract; `from_handle` checks the header first.
    unsafe { Snapshot::<M>::from_handle(s) }
        .ok()
        .flatten()
        .map(|s| &*s)
}
