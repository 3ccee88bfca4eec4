//! Anonymous shared memory: a mapping that a child forked after it is made
//! writes and its parent reads (the call clock, an isolated run's rows).

use crate::Error;

pub struct SharedMemory {
    start: *mut u8,
    len: usize,
}

// SAFETY: the mapping is plain memory owned by this value until drop; its
// users access it through atomics or under their own protocol.
unsafe impl Send for SharedMemory {}
// SAFETY: as above.
unsafe impl Sync for SharedMemory {}

impl SharedMemory {
    /// `len` zeroed bytes (at least one page), aligned to a page.
    pub fn new(len: usize) -> Result<SharedMemory, Error> {
        let len = len.max(1);
        // SAFETY: a fresh anonymous mapping; no existing memory is touched.
        let mapped = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED | libc::MAP_ANONYMOUS,
                -1,
                0,
            )
        };
        if mapped == libc::MAP_FAILED {
            return Err(Error::new(format!("cannot map {len} bytes of shared memory: {}", std::io::Error::last_os_error())));
        }
        Ok(SharedMemory { start: mapped as *mut u8, len })
    }

    pub fn as_ptr(&self) -> *mut u8 {
        self.start
    }
}

impl Drop for SharedMemory {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `new`, unmapped once.
        unsafe { libc::munmap(self.start as *mut libc::c_void, self.len) };
    }
}
