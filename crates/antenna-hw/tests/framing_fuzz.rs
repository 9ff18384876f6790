//! The frame decoder under arbitrary bytes: it never panics, and a valid frame after any
//! garbage is always read.

use antenna_hw::drivers::framing::{FrameDecoder, MAX_FRAME, MAX_PAYLOAD, encode_frame};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let mut d = FrameDecoder::new();
        for b in bytes {
            let _ = d.push(b);
        }
    }

    #[test]
    fn a_frame_after_any_garbage_comes_back_whole(
        garbage in proptest::collection::vec(any::<u8>(), 0..300),
        payload in proptest::collection::vec(any::<u8>(), 1..=MAX_PAYLOAD),
    ) {
        let mut d = FrameDecoder::new();
        for b in garbage {
            let _ = d.push(b);
        }
        let mut frame = [0u8; MAX_FRAME];
        let n = encode_frame(&payload, &mut frame).unwrap();
        let mut got = None;
        for &b in &frame[..n] {
            if let Some(Ok(p)) = d.push(b) {
                got = Some(p.to_vec());
            }
        }
        prop_assert_eq!(got, Some(payload));
    }
}
