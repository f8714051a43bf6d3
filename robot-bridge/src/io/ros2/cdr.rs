//! CDR (OMG XCDR version 1, little-endian) as ROS 2 puts it on the wire: a 4-byte
//! encapsulation header (`00 01 00 00`, CDR_LE), then every primitive aligned to its own size
//! counted from the end of that header, strings as a `u32` length that includes the
//! terminating NUL, and sequences as a `u32` count followed by their elements. An empty
//! sequence of doubles writes no padding (nothing is aligned when nothing is written), as
//! Fast-CDR and rosbags do.

use crate::error::PayloadError;

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Writes one CDR message.
#[derive(Debug)]
pub struct CdrWriter {
    bytes: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// A message holding only the encapsulation header.
    pub fn new() -> Self {
        Self {
            bytes: CDR_LE_HEADER.to_vec(),
        }
    }

    fn align(&mut self, size: usize) {
        let offset = self.bytes.len() - CDR_LE_HEADER.len();
        let padding = (size - offset % size) % size;
        self.bytes.extend(std::iter::repeat_n(0u8, padding));
    }

    /// A `uint32`.
    pub fn u32(&mut self, value: u32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, value: i32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, value: f64) {
        self.align(8);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// A `string`.
    pub fn string(&mut self, value: &str) {
        self.u32(value.len() as u32 + 1);
        self.bytes.extend_from_slice(value.as_bytes());
        self.bytes.push(0);
    }

    /// The length of a sequence.
    pub fn sequence_len(&mut self, len: usize) {
        self.u32(len as u32);
    }

    /// A `string[]`.
    pub fn strings(&mut self, values: &[String]) {
        self.sequence_len(values.len());
        for value in values {
            self.string(value);
        }
    }

    /// A `float64[]`.
    pub fn f64s(&mut self, values: &[f64]) {
        self.sequence_len(values.len());
        for &value in values {
            self.f64(value);
        }
    }

    /// The message, header included.
    pub fn finish(self) -> Vec<u8> {
        self.bytes
    }
}

/// Reads one CDR message, every read checked against the end of the bytes.
#[derive(Debug)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    at: usize,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header (little-endian plain CDR only).
    pub fn new(bytes: &'a [u8]) -> Result<Self, PayloadError> {
        match bytes.get(..4) {
            Some(header) if header[..2] == CDR_LE_HEADER[..2] => Ok(Self {
                body: &bytes[4..],
                at: 0,
            }),
            Some(header) => Err(PayloadError(format!(
                "CDR encapsulation {:02x} {:02x} is not little-endian plain CDR (00 01)",
                header[0], header[1]
            ))),
            None => Err(PayloadError(format!(
                "{} bytes are too short for a CDR message",
                bytes.len()
            ))),
        }
    }

    fn take(&mut self, size: usize, what: &str) -> Result<&'a [u8], PayloadError> {
        let start = self.at + (size - self.at % size) % size;
        let end = start + size;
        let bytes = self.body.get(start..end).ok_or_else(|| {
            PayloadError(format!(
                "the CDR message ends at byte {} inside {what}",
                self.body.len()
            ))
        })?;
        self.at = end;
        Ok(bytes)
    }

    /// A `uint32`.
    pub fn u32(&mut self, what: &str) -> Result<u32, PayloadError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// An `int32`.
    pub fn i32(&mut self, what: &str) -> Result<i32, PayloadError> {
        let b = self.take(4, what)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A `float64`.
    pub fn f64(&mut self, what: &str) -> Result<f64, PayloadError> {
        let b = self.take(8, what)?;
        let mut raw = [0u8; 8];
        raw.copy_from_slice(b);
        Ok(f64::from_le_bytes(raw))
    }

    /// The length of a sequence, checked against the bytes left (each element takes at least
    /// `element_size` bytes), so that a corrupt count cannot ask for a huge allocation.
    pub fn sequence_len(&mut self, element_size: usize, what: &str) -> Result<usize, PayloadError> {
        let len = self.u32(what)? as usize;
        let left = self.body.len().saturating_sub(self.at);
        if len.saturating_mul(element_size) > left {
            return Err(PayloadError(format!(
                "{what} claims {len} elements but only {left} bytes are left"
            )));
        }
        Ok(len)
    }

    /// A `string` (UTF-8, NUL-terminated).
    pub fn string(&mut self, what: &str) -> Result<String, PayloadError> {
        let len = self.sequence_len(1, what)?;
        if len == 0 {
            return Err(PayloadError(format!("{what}: a CDR string of length 0")));
        }
        let bytes = &self.body[self.at..self.at + len];
        self.at += len;
        let (text, nul) = bytes.split_at(len - 1);
        if nul != [0] {
            return Err(PayloadError(format!(
                "{what}: a CDR string without its NUL"
            )));
        }
        String::from_utf8(text.to_vec())
            .map_err(|_| PayloadError(format!("{what}: a string that is not UTF-8")))
    }

    /// A `string[]`.
    pub fn strings(&mut self, what: &str) -> Result<Vec<String>, PayloadError> {
        let len = self.sequence_len(5, what)?;
        (0..len).map(|_| self.string(what)).collect()
    }

    /// A `float64[]`.
    pub fn f64s(&mut self, what: &str) -> Result<Vec<f64>, PayloadError> {
        let len = self.sequence_len(8, what)?;
        (0..len).map(|_| self.f64(what)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_are_aligned_from_the_end_of_the_header_and_empty_ones_are_not() {
        let mut w = CdrWriter::new();
        w.string("ab");
        w.f64s(&[]);
        w.f64s(&[1.5]);
        let bytes = w.finish();
        // "ab": length 3 + 3 bytes (offset 7); empty sequence: count at 8..12; then a count at
        // 12..16 and the double aligned to 16.
        assert_eq!(&bytes[..4], &CDR_LE_HEADER);
        assert_eq!(bytes.len(), 4 + 24);
        assert_eq!(&bytes[4 + 16..], &1.5f64.to_le_bytes());
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.string("s").unwrap(), "ab");
        assert!(r.f64s("e").unwrap().is_empty());
        assert_eq!(r.f64s("d").unwrap(), vec![1.5]);
    }

    #[test]
    fn truncated_or_lying_messages_are_errors() {
        assert!(CdrReader::new(&[0, 1]).is_err());
        assert!(CdrReader::new(&[0, 0, 0, 0]).is_err(), "big-endian");
        let mut w = CdrWriter::new();
        w.u32(1_000_000);
        let bytes = w.finish();
        let error = CdrReader::new(&bytes)
            .unwrap()
            .f64s("position")
            .unwrap_err();
        assert!(error.0.contains("position claims 1000000"), "{error}");
    }
}
