//! Read access to the insides of an instance or an FMU state behind the importer's opaque
//! pointers, for a test kit that checks what a call left behind (feature `inspect`; the FMUs
//! never enable it). This is the one place outside [`crate::ffi`] that turns those pointers back
//! into the layer's types, and it checks the tag before it hands out a reference.

use crate::instance::{Instance, Model, Snapshot};
use crate::types::{Fmi2Component, Fmi2FmuState};

/// The live instance of `M` behind `c`; `None` for null or a freed instance.
///
/// # Safety
/// `c` must be null or a pointer returned by `fmi2Instantiate` of `M` and not yet released to
/// the allocator, and no FMI call on it may run while the reference is held.
pub unsafe fn instance<'a, M: Model>(c: Fmi2Component) -> Option<&'a Instance<M>> {
    // SAFETY: null or an instance of `M` (caller contract); the tag is read before it is used.
    let inst = unsafe { (c as *const Instance<M>).as_ref() }?;
    inst.is_valid().then_some(inst)
}

/// [`instance`], mutable: for a test that forces a state the model cannot reach by itself.
///
/// # Safety
/// As for [`instance`], and no other reference to the instance may exist while this one is held.
pub unsafe fn instance_mut<'a, M: Model>(c: Fmi2Component) -> Option<&'a mut Instance<M>> {
    // SAFETY: as in `instance`; exclusive by the caller's contract.
    let inst = unsafe { (c as *mut Instance<M>).as_mut() }?;
    inst.is_valid().then_some(inst)
}

/// The live FMU state of `M` behind `s`; `None` for null or a freed state.
///
/// # Safety
/// `s` must be null or a state made by `fmi2GetFMUstate` or `fmi2DeSerializeFMUstate` of `M` and
/// not yet released, and it may not be freed or overwritten while the reference is held.
pub unsafe fn snapshot<'a, M: Model>(s: Fmi2FmuState) -> Option<&'a Snapshot<M>> {
    // SAFETY: null or a snapshot of `M` (caller contract); the tag is read before it is used.
    let snap = unsafe { (s as *const Snapshot<M>).as_ref() }?;
    snap.is_valid().then_some(snap)
}
