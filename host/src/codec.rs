//! The host's one binary codec: plain records (`bytemuck::Pod`: integers, floats and arrays
//! of them) to and from bytes, for checkpoints and the decomposition's messages. Reading is
//! checked: every length is compared with the bytes that are there before anything is
//! allocated for it, and a short input gives `None`, never a panic.

// Records are written as the machine's bytes: the formats say little-endian, so a
// big-endian build would need byte swapping that nobody would test.
#[cfg(not(target_endian = "little"))]
compile_error!("blaze's binary formats are little-endian; this target is not");

use bytemuck::Pod;

/// Appends plain records to a byte buffer.
#[derive(Clone, Debug, Default)]
pub struct Writer(Vec<u8>);

impl Writer {
    /// One record.
    pub fn put<T: Pod>(&mut self, x: T) -> &mut Self {
        self.0.extend_from_slice(bytemuck::bytes_of(&x));
        self
    }

    /// Records one after the other (no length: the reader knows it or reads it first).
    pub fn put_all<T: Pod>(&mut self, xs: &[T]) -> &mut Self {
        self.0.extend_from_slice(bytemuck::cast_slice(xs));
        self
    }

    /// The bytes written so far.
    pub fn bytes(&self) -> &[u8] {
        &self.0
    }

    /// The buffer.
    pub fn into_bytes(self) -> Vec<u8> {
        self.0
    }
}

/// Reads plain records from bytes, each read checked against what is left.
#[derive(Debug)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes, at: 0 }
    }

    /// The next `len` bytes.
    pub fn take(&mut self, len: usize) -> Option<&'a [u8]> {
        let s = self.bytes.get(self.at..self.at.checked_add(len)?)?;
        self.at += len;
        Some(s)
    }

    /// One record (copied: the input need not be aligned for it).
    pub fn get<T: Pod>(&mut self) -> Option<T> {
        Some(bytemuck::pod_read_unaligned(self.take(size_of::<T>())?))
    }

    /// `count` records, refused before anything is allocated when fewer bytes are left.
    pub fn get_all<T: Pod>(&mut self, count: usize) -> Option<Vec<T>> {
        Some(bytemuck::pod_collect_to_vec(self.take(count.checked_mul(size_of::<T>())?)?))
    }

    /// Bytes read so far.
    pub fn position(&self) -> usize {
        self.at
    }

    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_short_input_is_refused() {
        let mut w = Writer::default();
        w.put(7u32).put(u64::MAX - 1).put_all(&[[1.5f32, -2.0, 0.0, 4.0]]).put(9u8);
        let bytes = w.into_bytes();
        assert_eq!(bytes.len(), 4 + 8 + 16 + 1);
        let mut r = Reader::new(&bytes);
        assert_eq!(r.get::<u32>(), Some(7));
        assert_eq!(r.get::<u64>(), Some(u64::MAX - 1));
        assert_eq!(r.get_all::<[f32; 4]>(1), Some(vec![[1.5, -2.0, 0.0, 4.0]]));
        assert_eq!((r.position(), r.remaining()), (28, 1));
        assert_eq!(r.get::<u32>(), None, "3 bytes short");
        assert_eq!(r.get::<u8>(), Some(9));
        // A length that would not fit is refused, not allocated.
        assert_eq!(Reader::new(&bytes).get_all::<u64>(usize::MAX / 4), None);
    }
}
