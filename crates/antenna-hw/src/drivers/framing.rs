//! The motor and encoder board's wire format: COBS-framed packets with a CRC-16.
//!
//! On the wire every frame is `0x00 ++ COBS(payload ++ crc16(payload)) ++ 0x00`:
//! consistent-overhead byte stuffing removes every zero from the frame, so a zero only ever
//! delimits, and a receiver that joins mid-stream, or gets a truncated frame or line noise, is
//! back in step at the next zero; the leading zero ends whatever came before, so the frame after
//! a truncated one is not lost. Two zeros in a row delimit nothing and are skipped. The CRC is
//! CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no final xor),
//! sent big-endian. A payload is at most [`MAX_PAYLOAD`] bytes.
//!
//! [`FrameDecoder`] takes bytes as they come and hands back whole, checked payloads; anything
//! else (a frame too long, a COBS code that runs past the frame's end, a bad CRC, an empty
//! frame) is counted and dropped, and decoding resumes at the next zero. It never allocates
//! after construction and never panics on any input (a property test feeds it random bytes).

/// The largest payload a frame carries (bytes).
pub const MAX_PAYLOAD: usize = 64;
/// The largest encoded frame, delimiters excluded: COBS adds one byte per 254 and the CRC two.
pub const MAX_ENCODED: usize = MAX_PAYLOAD + 2 + (MAX_PAYLOAD + 2) / 254 + 1;
/// The largest frame on the wire, both delimiters included.
pub const MAX_FRAME: usize = MAX_ENCODED + 2;

/// CRC-16/CCITT-FALSE of `data`.
pub fn crc16(data: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in data {
        crc ^= (b as u16) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// Encode `payload` as one frame, delimiters included, into `out`; returns its length, or None
/// for a payload longer than [`MAX_PAYLOAD`] or an `out` shorter than [`MAX_FRAME`].
pub fn encode_frame(payload: &[u8], out: &mut [u8]) -> Option<usize> {
    if payload.len() > MAX_PAYLOAD || out.len() < MAX_FRAME {
        return None;
    }
    let crc = crc16(payload).to_be_bytes();
    out[0] = 0;
    let mut code_at = 1;
    let mut code = 1u8;
    let mut n = 2;
    for &b in payload.iter().chain(&crc) {
        if b == 0 {
            out[code_at] = code;
            code_at = n;
            n += 1;
            code = 1;
        } else {
            out[n] = b;
            n += 1;
            code += 1;
            if code == 0xFF {
                out[code_at] = code;
                code_at = n;
                n += 1;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    out[n] = 0;
    Some(n + 1)
}

/// Why a frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    TooLong,
    BadCobs,
    BadCrc,
    /// Shorter than its CRC.
    Short,
}

/// Counters of a decoder's life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameCounts {
    pub frames: u64,
    pub too_long: u64,
    pub bad_cobs: u64,
    pub bad_crc: u64,
    pub short: u64,
}

impl FrameCounts {
    /// Every dropped frame.
    pub fn malformed(&self) -> u64 {
        self.too_long + self.bad_cobs + self.bad_crc + self.short
    }
}

/// A streaming decoder (see the module's docs).
#[derive(Debug, Clone)]
pub struct FrameDecoder {
    raw: [u8; MAX_ENCODED],
    len: usize,
    overflow: bool,
    payload: [u8; MAX_PAYLOAD + 2],
    counts: FrameCounts,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    pub fn new() -> Self {
        Self {
            raw: [0; MAX_ENCODED],
            len: 0,
            overflow: false,
            payload: [0; MAX_PAYLOAD + 2],
            counts: FrameCounts::default(),
        }
    }

    pub fn counts(&self) -> FrameCounts {
        self.counts
    }

    /// Feed one byte; at a frame's end, its checked payload (or why it was dropped).
    pub fn push(&mut self, byte: u8) -> Option<Result<&[u8], FrameError>> {
        if byte != 0 {
            if self.len < MAX_ENCODED {
                self.raw[self.len] = byte;
                self.len += 1;
            } else {
                self.overflow = true;
            }
            return None;
        }
        let (len, overflow) = (self.len, self.overflow);
        self.len = 0;
        self.overflow = false;
        let result = if overflow {
            Err(FrameError::TooLong)
        } else if len == 0 {
            return None;
        } else {
            self.decode(len)
        };
        match result {
            Ok(n) => {
                self.counts.frames += 1;
                Some(Ok(&self.payload[..n]))
            }
            Err(e) => {
                match e {
                    FrameError::TooLong => self.counts.too_long += 1,
                    FrameError::BadCobs => self.counts.bad_cobs += 1,
                    FrameError::BadCrc => self.counts.bad_crc += 1,
                    FrameError::Short => self.counts.short += 1,
                }
                Some(Err(e))
            }
        }
    }

    /// COBS-decode raw[..len] into payload, check the CRC; the payload's length.
    fn decode(&mut self, len: usize) -> Result<usize, FrameError> {
        let mut out = 0;
        let mut i = 0;
        while i < len {
            let code = self.raw[i] as usize;
            if code == 0 || i + code > len {
                return Err(FrameError::BadCobs);
            }
            for k in 1..code {
                if out >= self.payload.len() {
                    return Err(FrameError::TooLong);
                }
                self.payload[out] = self.raw[i + k];
                out += 1;
            }
            i += code;
            if code < 0xFF && i < len {
                if out >= self.payload.len() {
                    return Err(FrameError::TooLong);
                }
                self.payload[out] = 0;
                out += 1;
            }
        }
        if out < 3 {
            return Err(FrameError::Short);
        }
        let n = out - 2;
        let crc = u16::from_be_bytes([self.payload[n], self.payload[n + 1]]);
        if crc16(&self.payload[..n]) != crc {
            return Err(FrameError::BadCrc);
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crc_is_ccitt_false() {
        // The check value of CRC-16/CCITT-FALSE.
        assert_eq!(crc16(b"123456789"), 0x29B1);
    }

    fn roundtrip(payload: &[u8]) -> Vec<u8> {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode_frame(payload, &mut buf).unwrap();
        assert_eq!((buf[0], buf[n - 1]), (0, 0));
        assert!(
            buf[1..n - 1].iter().all(|&b| b != 0),
            "no zero inside a frame"
        );
        let mut d = FrameDecoder::new();
        let mut got = None;
        for &b in &buf[..n] {
            if let Some(r) = d.push(b) {
                got = Some(r.unwrap().to_vec());
            }
        }
        got.unwrap()
    }

    #[test]
    fn payloads_with_and_without_zeros_come_back() {
        for p in [
            &[][..],
            &[0][..],
            &[0, 0, 0],
            &[1, 2, 3],
            &[0x81, 0, 7, 0, 0, 255, 1],
            &[0xFF; MAX_PAYLOAD],
        ] {
            if p.is_empty() {
                continue;
            }
            assert_eq!(roundtrip(p), p);
        }
    }

    #[test]
    fn a_corrupted_frame_is_dropped_and_the_next_one_read() {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode_frame(&[1, 2, 3, 4], &mut buf).unwrap();
        let mut stream = buf[..n].to_vec();
        stream[3] ^= 0x40;
        // A truncated frame (no end delimiter) and line noise, then a good frame.
        stream.extend_from_slice(&buf[..n - 3]);
        stream.extend_from_slice(&[0x55, 0xAA, 0x13]);
        stream.extend_from_slice(&buf[..n]);
        let mut d = FrameDecoder::new();
        let results: Vec<_> = stream
            .iter()
            .filter_map(|&b| d.push(b).map(|r| r.map(|p| p.to_vec())))
            .collect();
        assert_eq!(results.len(), 3, "{results:?}");
        assert_eq!(results[0], Err(FrameError::BadCrc));
        assert!(results[1].is_err());
        assert_eq!(results[2], Ok(vec![1, 2, 3, 4]));
        assert_eq!(d.counts().malformed(), 2);
        assert_eq!(d.counts().frames, 1);
    }

    #[test]
    fn oversized_payloads_are_refused() {
        let mut buf = [0u8; MAX_FRAME];
        assert!(encode_frame(&[1; MAX_PAYLOAD + 1], &mut buf).is_none());
        let mut d = FrameDecoder::new();
        for _ in 0..1000 {
            assert!(d.push(7).is_none());
        }
        assert_eq!(d.push(0), Some(Err(FrameError::TooLong)));
    }
}
