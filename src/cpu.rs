//! What the CPU running this process can do, for the few hot loops that have a second build for
//! AVX2 (`#[target_feature]`): the sprite splat, the PNG row filter and the height field's
//! energy sums. Each of those gives the same results either way; only the time differs.

/// Whether this CPU has AVX2 (`std` caches the answer after the first call).
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
