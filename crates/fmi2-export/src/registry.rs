//! The live instances of this library, by handle. A handle is what the
//! importer holds as fmi2Component: a slot number and the slot's
//! generation, never a pointer. So a freed, foreign or made-up handle is
//! found unknown without reading any memory through it, and a freed
//! handle stays unknown even after its slot is used again.

use std::any::{Any, TypeId};
use std::sync::RwLock;

struct Slot {
    generation: u32,
    /// The instance's address and type, while it lives.
    live: Option<(usize, TypeId)>,
}

struct Registry {
    slots: Vec<Slot>,
    free: Vec<usize>,
}

static REGISTRY: RwLock<Registry> = RwLock::new(Registry { slots: Vec::new(), free: Vec::new() });

/// Most instances alive at once; handles hold the slot in 32 bits.
const MAX_SLOTS: usize = u32::MAX as usize - 1;

fn encode(index: usize, generation: u32) -> usize {
    ((generation as usize) << 32) | (index + 1)
}

fn decode(handle: usize) -> Option<(usize, u32)> {
    let index = (handle & 0xFFFF_FFFF).checked_sub(1)?;
    Some((index, (handle >> 32) as u32))
}

/// Keeps `value` alive under a new handle (never 0).
pub fn insert<T: Any>(value: Box<T>) -> Option<usize> {
    let mut registry = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    let address = Box::into_raw(value) as usize;
    let live = Some((address, TypeId::of::<T>()));
    let index = match registry.free.pop() {
        Some(index) => index,
        None if registry.slots.len() < MAX_SLOTS => {
            registry.slots.push(Slot { generation: 0, live: None });
            registry.slots.len() - 1
        }
        None => {
            // SAFETY: the address came from Box::into_raw just above.
            drop(unsafe { Box::from_raw(address as *mut T) });
            return None;
        }
    };
    let slot = &mut registry.slots[index];
    slot.generation = slot.generation.wrapping_add(1);
    slot.live = live;
    Some(encode(index, slot.generation))
}

/// The live value of type `T` behind `handle`, if there is one.
pub fn get<T: Any>(handle: usize) -> Option<*mut T> {
    let (index, generation) = decode(handle)?;
    let registry = REGISTRY.read().unwrap_or_else(|e| e.into_inner());
    let slot = registry.slots.get(index)?;
    match slot.live {
        Some((address, kind)) if slot.generation == generation && kind == TypeId::of::<T>() => Some(address as *mut T),
        _ => None,
    }
}

/// Takes the value behind `handle` out of the registry; `None` if the
/// handle is unknown, already removed, or of another type.
pub fn remove<T: Any>(handle: usize) -> Option<Box<T>> {
    let (index, generation) = decode(handle)?;
    let mut registry = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    let slot = registry.slots.get_mut(index)?;
    match slot.live {
        Some((address, kind)) if slot.generation == generation && kind == TypeId::of::<T>() => {
            slot.live = None;
            registry.free.push(index);
            // SAFETY: the address came from Box::into_raw in `insert` and was
            // live until this moment; it is now out of the registry, so no
            // later `get` hands it out again.
            Some(unsafe { Box::from_raw(address as *mut T) })
        }
        _ => None,
    }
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
        assert_eq!(remove::<u64>(a).map(|b| *b), Some(7));
        assert!(remove::<u64>(a).is_none(), "a second removal is ignored");
        let b = insert(Box::new(8u64)).unwrap();
        assert_ne!(a, b);
        assert!(get::<u64>(a).is_none(), "a freed handle stays unknown when its slot is reused");
        assert!(remove::<u64>(b).is_some());
    }
}
