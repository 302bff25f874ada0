//! The zlib stream of the `fast` PNG level: literals and runs of zero bytes, one dynamic Huffman
//! block whose code is made for the frame.
//!
//! fdeflate (the png crate's fast coder) codes the same kind of stream with one fixed code for
//! all PNGs, each byte looked up on its own and every 64 bits handed to a `Write`: it was 18 %
//! of a surface-rain render's CPU time (`perf`). Here the code comes from a histogram of every
//! 16th scanline, a table gives the bits of each pair of bytes at once (65,536 entries, rebuilt
//! per frame in ~0.07 ms), and four bytes' codes go into the stream as one store. In
//! `cargo bench --bench png` (1280×720, thread CPU time of the whole `fast` encode): surface-rain
//! 2.07 against 3.64 ms, fountain 2.72 against 4.13, files 1–4 % larger; the dark SPH frames
//! +0.1 ms.
//!
//! Like fdeflate: no matches except runs of zeros (a literal 0, then a match at distance 1),
//! which is where Up-filtered frames repeat; the decoder is any zlib inflater. The Huffman
//! codes themselves are made in `huffman`.

mod huffman;

use huffman::{canonical_codes, code_lengths};

/// Longest code: four codes fit the 56 bits one store may add, pairs of them the 27 bits of a
/// pair-table entry.
const MAX_BITS: u32 = 13;

/// Symbols of the literal/length alphabet: 256 literals, the end of block, 29 lengths.
const SYMBOLS: usize = 286;
const END_OF_BLOCK: usize = 256;
/// A match of 258 bytes, the longest.
const LENGTH_258: usize = 285;

/// Every `SAMPLE_STEP`th scanline makes the histogram.
pub const SAMPLE_STEP: usize = 16;

/// Length symbol (257..=285), its extra bits' count and their value for a match of `len` bytes
/// (3..=258): RFC 1951, 3.2.5.
fn length_symbol(len: u32) -> (usize, u32, u32) {
    const BASE: [u16; 29] = [
        3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115,
        131, 163, 195, 227, 258,
    ];
    const EXTRA: [u8; 29] = [
        0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0,
    ];
    debug_assert!((3..=258).contains(&len));
    let i = BASE.partition_point(|&b| u32::from(b) <= len) - 1;
    (257 + i, u32::from(EXTRA[i]), len - u32::from(BASE[i]))
}

/// How a run of `run` (≥ 1) zero bytes is written, by the coder and in the histogram alike: a
/// literal 0, then this many matches of 258 bytes at distance 1, then the bytes left, as one
/// more match if they are 3 or more (`length_symbol`), else as that many literal 0s.
fn split_run(run: u64) -> (u64, u32) {
    let left = run - 1;
    (left / 258, (left % 258) as u32)
}

/// How often the coder will write each symbol, counted on scanlines as [`Coder::line`] codes
/// them (runs of zeros are whole 8-byte words, as there).
#[derive(Clone)]
pub struct Histogram {
    counts: [u32; SYMBOLS],
    run: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: [0; SYMBOLS],
            run: 0,
        }
    }
}

impl Histogram {
    pub fn line(&mut self, line: &[u8]) {
        let mut words = line.chunks_exact(8);
        for w in &mut words {
            if u64::from_le_bytes(w.try_into().expect("8 bytes")) == 0 {
                self.run += 8;
                continue;
            }
            self.end_run();
            for &b in w {
                self.counts[usize::from(b)] += 1;
            }
        }
        for &b in words.remainder() {
            self.end_run();
            self.counts[usize::from(b)] += 1;
        }
    }

    fn end_run(&mut self) {
        if self.run == 0 {
            return;
        }
        let (long, tail) = split_run(self.run);
        self.run = 0;
        let count = |c: &mut u32, n: u64| *c = c.saturating_add(n.min(u64::from(u32::MAX)) as u32);
        count(&mut self.counts[0], 1);
        count(&mut self.counts[LENGTH_258], long);
        if tail >= 3 {
            count(&mut self.counts[length_symbol(tail).0], 1);
        } else {
            count(&mut self.counts[0], u64::from(tail));
        }
    }
}

/// Bits into a byte vector, least significant first. Up to 56 bits go in with one 8-byte store,
/// for which [`BitWriter::reserve`] must have made room.
struct BitWriter {
    out: Vec<u8>,
    /// Bits not yet complete bytes: fewer than 8.
    bits: u64,
    count: u32,
}

impl BitWriter {
    /// Room for `n` more bytes, and for the 8 that the last store writes past its bytes.
    fn reserve(&mut self, n: usize) {
        self.out.reserve(n.saturating_add(8));
    }

    #[inline(always)]
    fn put(&mut self, bits: u64, n: u32) {
        debug_assert!(n <= 56 && self.count < 8 && bits >> n == 0);
        self.bits |= bits << self.count;
        self.count += n;
        let len = self.out.len();
        assert!(
            self.out.capacity() - len >= 8,
            "BitWriter::reserve makes room first"
        );
        // SAFETY: the assertion above: 8 bytes of capacity past `len`; the bytes that are
        // complete (count / 8 of them) become part of the vector, the rest are overwritten by
        // the next store.
        unsafe {
            self.out
                .as_mut_ptr()
                .add(len)
                .cast::<u64>()
                .write_unaligned(self.bits.to_le());
            self.out.set_len(len + (self.count / 8) as usize);
        }
        self.bits >>= self.count & !7;
        self.count &= 7;
    }

    /// The bytes, the last one padded with zeros.
    fn finish(mut self) -> Vec<u8> {
        if self.count > 0 {
            self.out.push(self.bits as u8);
        }
        self.out
    }
}

/// One zlib stream: `new` writes the header and the code, `line` codes scanlines, `finish`
/// closes the block and appends the Adler-32 of everything coded. A stream that grows past its
/// cap is dropped on the spot (lines after it are ignored and `finish` says so): a frame of
/// noise would otherwise take up to 13 bits a byte, in memory, before the caller stored it.
pub struct Coder {
    w: BitWriter,
    codes: [u16; SYMBOLS],
    lens: [u8; SYMBOLS],
    /// Entry `a | b << 8`: the codes of bytes a then b, and in bits 27..32 their length.
    pairs: Box<[u32; 1 << 16]>,
    /// Zero bytes seen and not yet written.
    run: u64,
    adler: simd_adler32::Adler32,
    /// Most bytes the stream may take; past them it is given up.
    cap: usize,
    over: bool,
}

impl Coder {
    /// A stream whose code fits `histogram`; any byte and any run may still come (every
    /// symbol gets a code). `expect` bytes are expected in all, to size the output; the stream
    /// is given up once it takes more than `cap` bytes.
    pub fn new(histogram: &Histogram, expect: usize, cap: usize) -> Coder {
        // A run still open at the last line sampled counts too.
        let mut sampled = histogram.clone();
        sampled.end_run();
        let mut freqs = sampled.counts;
        for f in &mut freqs {
            *f = f.saturating_add(1);
        }
        let lens_v = code_lengths(&freqs, MAX_BITS);
        let codes_v = canonical_codes(&lens_v);
        let mut lens = [0u8; SYMBOLS];
        let mut codes = [0u16; SYMBOLS];
        lens.copy_from_slice(&lens_v);
        codes.copy_from_slice(&codes_v);
        // Row b holds the pairs (a, b): written in order, and the loop vectorises.
        let first: [u32; 256] =
            std::array::from_fn(|a| u32::from(codes[a]) | u32::from(lens[a]) << 27);
        let mut pairs: Box<[u32; 1 << 16]> = vec![0u32; 1 << 16]
            .into_boxed_slice()
            .try_into()
            .expect("65,536 entries");
        for (b, row) in pairs.chunks_exact_mut(256).enumerate() {
            let (code_b, len_b) = (u32::from(codes[b]), u32::from(lens[b]) << 27);
            for ((e, &f), &len_a) in row.iter_mut().zip(&first).zip(&lens[..256]) {
                *e = (f | code_b << len_a) + len_b;
            }
        }
        // Literals average well under 8 bits on a frame worth compressing.
        let mut w = BitWriter {
            out: Vec::with_capacity((expect / 2).min(cap) + 1024),
            bits: 0,
            count: 0,
        };
        // zlib: deflate with a 32 KiB window, no dictionary, "fastest" (CMF 0x78, FLG 0x01).
        w.out.extend_from_slice(&[0x78, 0x01]);
        w.reserve(256);
        // The last block, dynamic codes; 286 literal/length codes (HLIT 29), one distance code
        // (HDIST 0), all 19 code-length codes (HCLEN 15).
        w.put(0b101, 3);
        w.put(29 | 15 << 10, 14);
        // The code-length code: lengths 0..=15 at 4 bits each (a complete code), repeat codes
        // 16..=18 unused, in RFC 1951's order.
        const ORDER: [usize; 19] = [
            16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15,
        ];
        for s in ORDER {
            w.put(if s < 16 { 4 } else { 0 }, 3);
        }
        let length_codes = canonical_codes(&[4; 16]);
        // The 286 lengths, then the distance code's: one code, one bit (distance 1).
        w.reserve(SYMBOLS);
        for &l in lens.iter().chain([&1]) {
            w.put(u64::from(length_codes[usize::from(l)]), 4);
        }
        Coder {
            w,
            codes,
            lens,
            pairs,
            run: 0,
            adler: simd_adler32::Adler32::new(),
            cap,
            over: false,
        }
    }

    #[inline(always)]
    fn symbol(&mut self, s: usize) {
        self.w
            .put(u64::from(self.codes[s]), u32::from(self.lens[s]));
    }

    /// Write the zero bytes counted, as [`split_run`] says (a match's distance code is one 0
    /// bit).
    fn end_run(&mut self) {
        if self.run == 0 {
            return;
        }
        let (long, tail) = split_run(self.run);
        self.run = 0;
        self.w.reserve(16 + long as usize * 2);
        self.symbol(0);
        let (code, len) = (
            u64::from(self.codes[LENGTH_258]),
            u32::from(self.lens[LENGTH_258]),
        );
        for _ in 0..long {
            self.w.put(code, len + 1);
        }
        if tail >= 3 {
            let (s, extra_bits, extra) = length_symbol(tail);
            let (code, len) = (u64::from(self.codes[s]), u32::from(self.lens[s]));
            self.w
                .put(code | u64::from(extra) << len, len + extra_bits + 1);
        } else {
            for _ in 0..tail {
                self.symbol(0);
            }
        }
    }

    /// Code the bytes of one scanline (its filter byte included).
    pub fn line(&mut self, line: &[u8]) {
        if self.over {
            return;
        }
        self.code(line);
        if self.w.out.len() > self.cap {
            self.over = true;
            self.w.out = Vec::new();
        }
    }

    fn code(&mut self, line: &[u8]) {
        self.adler.write(line);
        // A literal takes at most 13 bits, under 2 bytes.
        self.w.reserve(line.len().saturating_mul(2));
        let mut words = line.chunks_exact(8);
        const CODE: u32 = (1 << 27) - 1;
        for word in &mut words {
            let x = u64::from_le_bytes(word.try_into().expect("8 bytes"));
            if x == 0 {
                self.run += 8;
                continue;
            }
            if self.run > 0 {
                self.end_run();
                self.w.reserve(line.len().saturating_mul(2));
            }
            let p = &self.pairs;
            let e = [
                p[(x & 0xFFFF) as usize],
                p[(x >> 16 & 0xFFFF) as usize],
                p[(x >> 32 & 0xFFFF) as usize],
                p[(x >> 48) as usize],
            ];
            let lo = u64::from(e[0] & CODE) | u64::from(e[1] & CODE) << (e[0] >> 27);
            let hi = u64::from(e[2] & CODE) | u64::from(e[3] & CODE) << (e[2] >> 27);
            self.w.put(lo, (e[0] >> 27) + (e[1] >> 27));
            self.w.put(hi, (e[2] >> 27) + (e[3] >> 27));
        }
        for &b in words.remainder() {
            self.end_run();
            self.w.reserve(8);
            self.symbol(usize::from(b));
        }
    }

    /// The whole zlib stream; `None` if it grew past its cap.
    pub fn finish(mut self) -> Option<Vec<u8>> {
        if self.over {
            return None;
        }
        self.end_run();
        self.w.reserve(8);
        self.symbol(END_OF_BLOCK);
        let adler = self.adler.finish();
        let mut out = self.w.finish();
        out.extend_from_slice(&adler.to_be_bytes());
        (out.len() <= self.cap).then_some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inflate(z: &[u8]) -> Vec<u8> {
        fdeflate::decompress_to_vec(z).expect("a valid zlib stream")
    }

    /// Code `lines` with a histogram of every `step`th of them.
    fn compress(lines: &[Vec<u8>], step: usize) -> Vec<u8> {
        let mut h = Histogram::default();
        for l in lines.iter().step_by(step) {
            h.line(l);
        }
        let mut c = Coder::new(&h, lines.iter().map(Vec::len).sum(), usize::MAX);
        for l in lines {
            c.line(l);
        }
        c.finish().expect("no cap")
    }

    fn noise(seed: u64, n: usize) -> Vec<u8> {
        let mut x = seed | 1;
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 24) as u8
            })
            .collect()
    }

    #[test]
    fn length_symbols_follow_the_rfcs_table() {
        assert_eq!(length_symbol(3), (257, 0, 0));
        assert_eq!(length_symbol(10), (264, 0, 0));
        assert_eq!(length_symbol(11), (265, 1, 0));
        assert_eq!(length_symbol(12), (265, 1, 1));
        assert_eq!(length_symbol(130), (280, 4, 15));
        assert_eq!(length_symbol(257), (284, 5, 30));
        assert_eq!(length_symbol(258), (285, 0, 0));
    }

    #[test]
    fn round_trips_noise_zeros_runs_and_odd_lengths() {
        let mut cases: Vec<Vec<Vec<u8>>> = vec![
            vec![vec![]],
            vec![vec![7]],
            vec![noise(1, 3841); 9],
            vec![vec![0; 3841]; 30],
            (0..40).map(|i| noise(i, 1 + i as usize * 37)).collect(),
        ];
        // Runs of every length round a word's edge and past 258, between literals.
        let mut runs = Vec::new();
        for n in 0..600 {
            runs.push(1 + n as u8 % 200);
            runs.extend(std::iter::repeat_n(0, n));
        }
        cases.push(runs.chunks(1001).map(<[u8]>::to_vec).collect());
        for lines in &cases {
            for step in [1, 16] {
                let z = compress(lines, step);
                assert_eq!(inflate(&z), lines.concat());
            }
        }
    }

    #[test]
    fn a_histogram_blind_to_what_comes_still_codes_it() {
        // The sample sees only zeros; the rest is noise and every run length.
        let mut lines = vec![vec![0u8; 4000]];
        lines.push(noise(9, 5000));
        lines.push(
            (0..3000)
                .map(|i| if i % 97 < 60 { 0 } else { i as u8 })
                .collect(),
        );
        let mut h = Histogram::default();
        h.line(&lines[0]);
        let mut c = Coder::new(&h, 12_000, usize::MAX);
        for l in &lines {
            c.line(l);
        }
        assert_eq!(inflate(&c.finish().expect("no cap")), lines.concat());
    }

    #[test]
    fn a_stream_past_its_cap_is_given_up_at_once() {
        // Noise under a code made for zeros: far more than 8 bits a byte.
        let mut h = Histogram::default();
        h.line(&[0; 4000]);
        let lines: Vec<Vec<u8>> = (0..50).map(|i| noise(i, 4000)).collect();
        let mut c = Coder::new(&h, 200_000, 100_000);
        for (i, l) in lines.iter().enumerate() {
            c.line(l);
            assert!(
                c.w.out.len() <= 100_000,
                "line {i}: {} bytes held",
                c.w.out.len()
            );
        }
        assert!(c.over && c.w.out.capacity() == 0, "the buffer is freed");
        assert!(c.finish().is_none());
        // Under a cap it does not reach, the same stream is whole.
        let mut c = Coder::new(&h, 200_000, 10_000_000);
        for l in &lines {
            c.line(l);
        }
        assert_eq!(inflate(&c.finish().expect("under the cap")), lines.concat());
    }

    #[test]
    fn zlib_reads_the_stream_too() {
        use std::io::Read;
        let lines: Vec<Vec<u8>> = (0..20).map(|i| noise(i, 999)).collect();
        let z = compress(&lines, 4);
        let mut back = Vec::new();
        flate2::read::ZlibDecoder::new(&z[..])
            .read_to_end(&mut back)
            .expect("zlib accepts the stream");
        assert_eq!(back, lines.concat());
    }
}
