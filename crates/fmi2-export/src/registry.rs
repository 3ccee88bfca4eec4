//! The live instances of this library, by handle. A handle is what the
//! importer holds as fmi2Component: a slot number and the slot's
//! generation, never a pointer. So a freed, foreign or made-up handle is
//! found unknown without reading any memory through it, and a freed
//! handle stays unknown even after its slot is used again.
//!
//! Looking a handle up takes two atomic loads and no lock, since every FMI
//! call does it; adding and removing take a lock.

use std::any::TypeId;
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Most instances of one library alive at once.
pub const CAPACITY: usize = 1 << 16;

struct Slot {
    /// Bumped when an instance moves in and when it leaves, so a handle
    /// matches only while its instance lives.
    generation: AtomicU32,
    address: AtomicUsize,
    /// Which type lives here ([`kind_of`]).
    kind: AtomicU64,
}

#[allow(clippy::declare_interior_mutable_const)] // a template for the array, each element its own
const EMPTY: Slot = Slot { generation: AtomicU32::new(0), address: AtomicUsize::new(0), kind: AtomicU64::new(0) };
static SLOTS: [Slot; CAPACITY] = [EMPTY; CAPACITY];

/// Slots freed and the number ever used.
struct Free {
    slots: Vec<usize>,
    used: usize,
}

static FREE: Mutex<Free> = Mutex::new(Free { slots: Vec::new(), used: 0 });

/// A tag per type: the address of a function monomorphized for it. Each
/// returns its own type's TypeId, so no two can be folded into one.
fn kind_of<T: 'static>() -> u64 {
    fn tag<T: 'static>() -> TypeId {
        TypeId::of::<T>()
    }
    tag::<T> as *const () as usize as u64
}

fn encode(index: usize, generation: u32) -> usize {
    ((generation as usize) << 32) | (index + 1)
}

fn decode(handle: usize) -> Option<(usize, u32)> {
    let index = (handle & 0xFFFF_FFFF).checked_sub(1)?;
    (index < CAPACITY).then_some((index, (handle >> 32) as u32))
}

/// Keeps `value` alive under a new handle (never 0); `None` when
/// [`CAPACITY`] instances are alive.
pub fn insert<T: 'static>(value: Box<T>) -> Option<usize> {
    let mut free = FREE.lock().unwrap_or_else(|e| e.into_inner());
    let index = match free.slots.pop() {
        Some(index) => index,
        None if free.used < CAPACITY => {
            free.used += 1;
            free.used - 1
        }
        None => return None,
    };
    let slot = &SLOTS[index];
    slot.address.store(Box::into_raw(value) as usize, Ordering::Relaxed);
    slot.kind.store(kind_of::<T>(), Ordering::Relaxed);
    let generation = slot.generation.load(Ordering::Relaxed).wrapping_add(1);
    slot.generation.store(generation, Ordering::Release);
    Some(encode(index, generation))
}

/// The live value of type `T` behind `handle`, if there is one.
pub fn get<T: 'static>(handle: usize) -> Option<*mut T> {
    let (index, generation) = decode(handle)?;
    let slot = &SLOTS[index];
    if slot.generation.load(Ordering::Acquire) != generation || slot.kind.load(Ordering::Relaxed) != kind_of::<T>() {
        return None;
    }
    Some(slot.address.load(Ordering::Relaxed) as *mut T)
}

/// Takes the value behind `handle` out of the registry; `None` if the
/// handle is unknown, already removed, or of another type.
pub fn remove<T: 'static>(handle: usize) -> Option<Box<T>> {
    let (index, generation) = decode(handle)?;
    let mut free = FREE.lock().unwrap_or_else(|e| e.into_inner());
    let slot = &SLOTS[index];
    if slot.generation.load(Ordering::Acquire) != generation || slot.kind.load(Ordering::Relaxed) != kind_of::<T>() {
        return None;
    }
    slot.generation.store(generation.wrapping_add(1), Ordering::Release);
    let address = slot.address.swap(0, Ordering::Relaxed);
    free.slots.push(index);
    // SAFETY: the address came from Box::into_raw in `insert` and was live
    // until this moment; the generation has moved on, so no later `get`
    // hands it out again.
    Some(unsafe { Box::from_raw(address as *mut T) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handles_are_checked_by_slot_generation_and_type() {
        let a = insert(Box::new(7u64)).unwrap();
        // SAFETY: `a` is live; nothing else touches it.
        assert_eq!(get::<u64>(a).map(|p| unsafe { *p }), Some(7));
        assert!(get::<u32>(a).is_none(), "another type");
        assert!(get::<u64>(0).is_none() && get::<u64>(a ^ (1 << 40)).is_none(), "made-up handles");
        assert!(get::<u64>(usize::MAX).is_none(), "a slot past the capacity");
        assert_eq!(remove::<u64>(a).map(|b| *b), Some(7));
        assert!(remove::<u64>(a).is_none(), "a second removal is ignored");
        let b = insert(Box::new(8u64)).unwrap();
        assert_ne!(a, b);
        assert!(get::<u64>(a).is_none(), "a freed handle stays unknown when its slot is reused");
        assert!(remove::<u64>(b).is_some());
    }
}
