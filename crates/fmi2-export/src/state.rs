//! The serialized FMU state: a versioned, length-checked, checksummed
//! container around the framework's own fields and the model's bytes.
//!
//! ```text
//! "FMI2STAT" | format u32 | payload length u64 | CRC-32 of the payload u32 | payload
//! payload: GUID length u32, GUID | model state layout u32 | phase u8 | time f64
//!          | stop time defined u8, stop time f64 | terminated u8 | dirty u8 | model bytes
//! ```
//!
//! All numbers little-endian. Reading allocates nothing beyond the given
//! buffer: every length is checked against what is left before it is used.

/// The framework's part of an FMU state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub phase: u8,
    pub time: f64,
    pub stop_time: Option<f64>,
    pub terminated: bool,
    pub dirty: bool,
}

const TAG: [u8; 8] = *b"FMI2STAT";
/// 3: length and checksum in the header, the model's bytes its own.
pub const FORMAT: u32 = 3;
const HEADER: usize = 8 + 4 + 8 + 4;

/// The bytes of a state with this frame and these model bytes.
pub fn write(guid: &str, layout: u32, frame: &Frame, model: &[u8]) -> Vec<u8> {
    let mut payload = Vec::with_capacity(4 + guid.len() + 4 + 1 + 8 + 9 + 2 + model.len());
    payload.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    payload.extend_from_slice(guid.as_bytes());
    payload.extend_from_slice(&layout.to_le_bytes());
    payload.push(frame.phase);
    payload.extend_from_slice(&frame.time.to_le_bytes());
    payload.push(frame.stop_time.is_some() as u8);
    payload.extend_from_slice(&frame.stop_time.unwrap_or(0.0).to_le_bytes());
    payload.push(frame.terminated as u8);
    payload.push(frame.dirty as u8);
    payload.extend_from_slice(model);
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(&TAG);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// A cursor that refuses to read past the end.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if n > self.0.len() {
            return Err(format!("serialized FMU state is truncated: {what} needs {n} bytes, {} are left", self.0.len()));
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }

    fn u8(&mut self, what: &str) -> Result<u8, String> {
        Ok(self.take(1, what)?[0])
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }

    fn f64(&mut self, what: &str) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64(what)?))
    }

    fn flag(&mut self, what: &str) -> Result<bool, String> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(format!("serialized FMU state is corrupt: {what} is {other}, not 0 or 1")),
        }
    }
}

/// Checks a state's header, checksum, GUID and layout, and returns its
/// frame and the model's bytes (borrowed from `bytes`).
pub fn read<'a>(bytes: &'a [u8], guid: &str, layout: u32) -> Result<(Frame, &'a [u8]), String> {
    let mut r = Reader(bytes);
    if r.take(TAG.len(), "the tag").ok() != Some(&TAG[..]) {
        return Err("the bytes are not a serialized FMU state of this framework".into());
    }
    let format = r.u32("the format")?;
    if format != FORMAT {
        return Err(format!("serialized FMU state has format {format}, this FMU reads format {FORMAT}"));
    }
    let length = r.u64("the length")?;
    let crc = r.u32("the checksum")?;
    if length != r.0.len() as u64 {
        return Err(format!("serialized FMU state claims {length} bytes of payload but holds {}", r.0.len()));
    }
    if crc32fast::hash(r.0) != crc {
        return Err("serialized FMU state is corrupt: its checksum does not match".into());
    }
    let guid_length = r.u32("the GUID's length")? as usize;
    let stored = r.take(guid_length, "the GUID")?;
    if stored != guid.as_bytes() {
        return Err(format!("serialized FMU state belongs to GUID {}, not {guid}", String::from_utf8_lossy(stored)));
    }
    let stored_layout = r.u32("the state layout")?;
    if stored_layout != layout {
        return Err(format!(
            "serialized FMU state has layout {stored_layout} of the model's state, this binary reads layout {layout}"
        ));
    }
    let phase = r.u8("the phase")?;
    let time = r.f64("the time")?;
    let has_stop = r.flag("the stop-time flag")?;
    let stop = r.f64("the stop time")?;
    let terminated = r.flag("the terminated flag")?;
    let dirty = r.flag("the dirty flag")?;
    if !time.is_finite() || (has_stop && !stop.is_finite()) {
        return Err(format!("serialized FMU state is corrupt: time {time}, stop time {stop}"));
    }
    Ok((Frame { phase, time, stop_time: has_stop.then_some(stop), terminated, dirty }, r.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: Frame = Frame { phase: 2, time: 1.5, stop_time: Some(3.0), terminated: false, dirty: false };

    #[test]
    fn a_state_reads_back_and_every_corruption_is_refused() {
        let bytes = write("{g}", 7, &FRAME, b"model");
        assert_eq!(read(&bytes, "{g}", 7).unwrap(), (FRAME, &b"model"[..]));
        assert!(read(&bytes, "{h}", 7).unwrap_err().contains("GUID"));
        assert!(read(&bytes, "{g}", 8).unwrap_err().contains("layout"));
        for cut in 0..bytes.len() {
            assert!(read(&bytes[..cut], "{g}", 7).is_err(), "truncated at {cut}");
        }
        for k in 0..bytes.len() {
            for bit in 0..8 {
                let mut flipped = bytes.clone();
                flipped[k] ^= 1 << bit;
                assert!(read(&flipped, "{g}", 7).is_err(), "bit {bit} of byte {k}");
            }
        }
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(512),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        /// Any bytes: refused or read back, never a panic or a huge allocation.
        #[test]
        fn arbitrary_bytes_are_refused_without_panicking(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
            let _ = read(&bytes, "{g}", 1);
        }

        /// A state with its bytes changed anywhere is refused.
        #[test]
        fn a_changed_state_is_refused(model in prop::collection::vec(any::<u8>(), 0..64), at in any::<usize>(), flip in 1..=255u8) {
            let frame = Frame { phase: 2, time: 0.5, stop_time: None, terminated: false, dirty: false };
            let mut bytes = write("{g}", 1, &frame, &model);
            let k = at % bytes.len();
            bytes[k] ^= flip;
            let refused = read(&bytes, "{g}", 1).is_err();
            prop_assert!(refused);
        }
    }
}
