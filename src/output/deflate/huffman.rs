//! Huffman codes for the `fast` level's stream: code lengths of at most a given number of bits,
//! and the canonical codes for them (RFC 1951, 3.2.2).

/// Huffman code lengths for `freqs`: every symbol with a count gets a code of at most `limit`
/// bits, and with two or more such symbols the code is complete (Kraft's sum is exactly 1: zlib
/// refuses an incomplete literal/length code).
///
/// Huffman's lengths (two queues over the sorted counts), clamped to `limit`; the clamp makes
/// the sum too large by less than one unit of 2^-limit per clamped symbol, which lengthening the
/// rarest codes below the limit takes back, and any room that leaves is filled by shortening.
pub(crate) fn code_lengths(freqs: &[u32], limit: u32) -> Vec<u8> {
    assert!(
        limit <= 15,
        "deflate's codes are at most 15 bits, not {limit}"
    );
    let mut lens = vec![0u8; freqs.len()];
    let mut used: Vec<usize> = (0..freqs.len()).filter(|&s| freqs[s] > 0).collect();
    if used.len() < 2 {
        for &s in &used {
            lens[s] = 1;
        }
        return lens;
    }
    assert!(
        used.len() <= 1 << limit,
        "{} symbols cannot fit {limit} bits",
        used.len()
    );
    used.sort_by_key(|&s| (freqs[s], s));
    let m = used.len();
    // Leaves 0..m in order of weight, then the internal nodes, made in order of weight too.
    let mut weight: Vec<u64> = used.iter().map(|&s| u64::from(freqs[s])).collect();
    weight.resize(2 * m - 1, 0);
    let mut parent = vec![0usize; 2 * m - 1];
    let (mut leaf, mut node) = (0, m);
    for next in m..2 * m - 1 {
        let mut lightest = || {
            if leaf < m && (node == next || weight[leaf] <= weight[node]) {
                leaf += 1;
                leaf - 1
            } else {
                node += 1;
                node - 1
            }
        };
        let (a, b) = (lightest(), lightest());
        weight[next] = weight[a] + weight[b];
        parent[a] = next;
        parent[b] = next;
    }
    let mut depth = vec![0u32; 2 * m - 1];
    for k in (0..2 * m - 2).rev() {
        depth[k] = depth[parent[k]] + 1;
    }
    let mut d: Vec<u32> = depth[..m].iter().map(|&x| x.min(limit)).collect();
    // Kraft's sum minus 1, in units of 2^-limit.
    let mut excess: i64 = d.iter().map(|&x| 1i64 << (limit - x)).sum::<i64>() - (1i64 << limit);
    while excess > 0 {
        // The rarest of the longest codes still below the limit.
        let k = (0..m)
            .filter(|&k| d[k] < limit)
            .max_by_key(|&k| (d[k], std::cmp::Reverse(k)))
            .expect("a sum above 1 has a code below the limit");
        excess -= 1i64 << (limit - d[k] - 1);
        d[k] += 1;
    }
    while excess < 0 {
        // The commonest of the shortest codes whose halving still fits the room.
        let k = (0..m)
            .rev()
            .filter(|&k| d[k] > 1 && (1i64 << (limit - d[k])) <= -excess)
            .min_by_key(|&k| d[k])
            .expect("room is a multiple of the longest code's share");
        excess += 1i64 << (limit - d[k]);
        d[k] -= 1;
    }
    for (k, &s) in used.iter().enumerate() {
        lens[s] = d[k] as u8;
    }
    lens
}

/// The canonical codes for `lens` (RFC 1951, 3.2.2), bit-reversed: deflate sends a code's most
/// significant bit first into a stream filled from each byte's least significant bit.
pub(crate) fn canonical_codes(lens: &[u8]) -> Vec<u16> {
    let mut count = [0u16; 16];
    for &l in lens {
        count[usize::from(l)] += 1;
    }
    count[0] = 0;
    let mut next = [0u16; 16];
    let mut code = 0u16;
    for l in 1..16 {
        code = (code + count[l - 1]) << 1;
        next[l] = code;
    }
    lens.iter()
        .map(|&l| {
            if l == 0 {
                return 0;
            }
            let c = next[usize::from(l)];
            next[usize::from(l)] += 1;
            c.reverse_bits() >> (16 - l)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::{MAX_BITS, SYMBOLS};
    use super::*;

    fn kraft(lens: &[u8]) -> f64 {
        lens.iter()
            .filter(|&&l| l > 0)
            .map(|&l| 0.5f64.powi(i32::from(l)))
            .sum()
    }

    #[test]
    fn lengths_are_complete_and_within_the_limit_however_skewed() {
        // Fibonacci counts make Huffman's deepest trees: 40 symbols would want 39 bits.
        let mut fib = vec![1u32, 1];
        while fib.len() < 40 {
            let n = fib.len();
            fib.push(fib[n - 1].saturating_add(fib[n - 2]));
        }
        for freqs in [
            fib,
            vec![1; SYMBOLS],
            (0..SYMBOLS as u32).map(|s| 1 + s * s * s).collect(),
            vec![5, 0, 0, 7, 0, 1],
        ] {
            let lens = code_lengths(&freqs, MAX_BITS);
            assert!(lens.iter().all(|&l| u32::from(l) <= MAX_BITS));
            for (f, l) in freqs.iter().zip(&lens) {
                assert_eq!(
                    *f > 0,
                    *l > 0,
                    "a code for each symbol used, none for the others"
                );
            }
            assert_eq!(kraft(&lens), 1.0, "{freqs:?} → {lens:?}");
        }
    }

    #[test]
    fn unconstrained_lengths_are_huffmans() {
        // Counts 1, 1, 2, 4, 8: Huffman's lengths 4, 4, 3, 2, 1 (cost 1·4+1·4+2·3+4·2+8·1 = 30).
        assert_eq!(code_lengths(&[1, 1, 2, 4, 8], 13), [4, 4, 3, 2, 1]);
        assert_eq!(code_lengths(&[3, 3, 3, 3], 13), [2, 2, 2, 2]);
        assert_eq!(code_lengths(&[0, 9, 0], 13), [0, 1, 0]);
    }

    #[test]
    fn canonical_codes_match_rfc_1951s_example() {
        // RFC 1951, 3.2.2: lengths (3, 3, 3, 3, 3, 2, 4, 4) give codes 010, 011, 100, 101, 110,
        // 00, 1110, 1111, sent most significant bit first (here: reversed).
        let codes = canonical_codes(&[3, 3, 3, 3, 3, 2, 4, 4]);
        let want: [(u16, u32); 8] = [
            (0b010, 3),
            (0b011, 3),
            (0b100, 3),
            (0b101, 3),
            (0b110, 3),
            (0b00, 2),
            (0b1110, 4),
            (0b1111, 4),
        ];
        for (c, (w, n)) in codes.iter().zip(want) {
            assert_eq!(*c, w.reverse_bits() >> (16 - n));
        }
    }
}
