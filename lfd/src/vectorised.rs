//! Runtime choice of wider vector code for the few loops that dominate a `learn`.
//!
//! A portable x86-64 build may only use SSE2, two `f64` per instruction. The foot-point
//! loops and the E-step's log-sum-exp vectorise four-wide with AVX2: the crate built whole
//! for x86-64-v3 ran a default `learn` of 永 in 12.4 ms against 15.6 ms (criterion), and
//! profiles put most of that gain in these three loops (with only them widened, a `learn`
//! process took 19.2 ms of CPU against 22.0 ms). Building the whole workspace for x86-64-v3
//! would stop the binaries starting on CPUs without AVX2 (Baxter's own 2012 PC among them),
//! so only these loops get a second copy compiled for AVX2 and FMA, chosen when the running
//! CPU has both.
//!
//! Where the CPU also has AVX-512 (F, DQ, VL) a third copy runs them eight-wide: on this
//! project's Xeon, interleaved runs of `quill learn data/u6c38_n3.json` (300 pairs) took a
//! median of 25.3 ms of CPU against 26.7 ms with the AVX2 copy, with byte-identical skills on
//! all 13 `data/` sets.
//!
//! The results do not depend on the copy taken: Rust never contracts `a * b + c` into a
//! fused multiply-add or reorders a floating-point sum on its own, so every copy performs
//! the same IEEE operations in the same order, only more of them per instruction (checked:
//! skills byte-identical on the shipped sets, and a unit test below).

/// Defines `fn $name` whose body is compiled three times, for the baseline target and (on
/// x86-64) for AVX2 + FMA and for AVX-512, and runs the widest copy the CPU supports. The
/// body is inlined into every copy, with whatever `#[inline]` functions it calls.
macro_rules! vectorised {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($($arg:ident: $type:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$meta])*
        $vis fn $name($($arg: $type),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $type),*) $(-> $ret)? $body

            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
                fn wider($($arg: $type),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512dq")
                    && std::is_x86_feature_detected!("avx512vl")
                    && std::is_x86_feature_detected!("fma")
                {
                    // SAFETY: `wider` differs from `body` only in being compiled for AVX-512
                    // (F, DQ, VL), AVX2 and FMA, and the running CPU has just been seen to
                    // support all of them.
                    #[allow(unsafe_code)]
                    return unsafe { wider($($arg),*) };
                }
                #[target_feature(enable = "avx2,fma")]
                fn wide($($arg: $type),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
                {
                    // SAFETY: `wide` differs from `body` only in being compiled for AVX2 and
                    // FMA, and the running CPU has just been seen to support both.
                    #[allow(unsafe_code)]
                    return unsafe { wide($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

pub(crate) use vectorised;

#[cfg(test)]
mod tests {
    vectorised! {
        /// A loop of the kind the macro serves (elementwise, then an ordered sum).
        fn sum_of_scaled_roots(values: &[f64], scale: f64) -> f64 {
            let roots: Vec<f64> = values.iter().map(|v| (v * scale).sqrt() / 3.0).collect();
            roots.iter().sum()
        }
    }

    #[test]
    fn both_copies_give_the_same_bits() {
        let values: Vec<f64> = (0..1001).map(|i| 1.0 + (i as f64 * 0.37).sin()).collect();
        let expected: f64 = values.iter().map(|v| (v * 1.7).sqrt() / 3.0).sum();
        assert_eq!(
            sum_of_scaled_roots(&values, 1.7).to_bits(),
            expected.to_bits()
        );
    }
}
