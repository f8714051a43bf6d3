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
//! skills byte-identical on the shipped sets, and the unit tests below run every copy the CPU
//! can, down to a whole learn of 永).

/// Defines `fn $name` whose body is compiled three times, for the baseline target and (on
/// x86-64) for AVX2 + FMA and for AVX-512, and runs the copy [`width`] names. The body is
/// inlined into every copy, with whatever `#[inline]` functions it calls.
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
                #[target_feature(enable = "avx2,fma")]
                fn wide($($arg: $type),*) $(-> $ret)? {
                    body($($arg),*)
                }
                match $crate::runtime::vectorised::width() {
                    // SAFETY: `wider` differs from `body` only in being compiled for AVX-512
                    // (F, DQ, VL), AVX2 and FMA, and `width` names it only when the running
                    // CPU supports all of them.
                    #[allow(unsafe_code)]
                    $crate::runtime::vectorised::Width::Avx512 => return unsafe { wider($($arg),*) },
                    // SAFETY: `wide` differs from `body` only in being compiled for AVX2 and
                    // FMA, and `width` names it only when the running CPU supports both.
                    #[allow(unsafe_code)]
                    $crate::runtime::vectorised::Width::Avx2 => return unsafe { wide($($arg),*) },
                    $crate::runtime::vectorised::Width::Baseline => {}
                }
            }
            body($($arg),*)
        }
    };
}

/// The copies [`vectorised!`] compiles, narrowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Width {
    /// The build's own target (SSE2 on x86-64).
    Baseline,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512 F, DQ and VL, with AVX2 and FMA.
    Avx512,
}

/// The widest copy the running CPU supports (the feature tests are cached by `std`). In this
/// crate's unit tests, no wider than [`tests::with_width`] allows.
#[inline]
pub(crate) fn width() -> Width {
    let widest = supported();
    #[cfg(test)]
    let widest = widest.min(tests::allowed());
    widest
}

/// The widest copy the running CPU supports.
#[inline]
fn supported() -> Width {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
        if avx2
            && std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512dq")
            && std::is_x86_feature_detected!("avx512vl")
        {
            return Width::Avx512;
        }
        if avx2 {
            return Width::Avx2;
        }
    }
    Width::Baseline
}

pub(crate) use vectorised;

#[cfg(test)]
pub(crate) mod tests {
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicU8, Ordering};

    use super::{Width, supported};

    /// The widest copy the unit tests allow now (`u8::MAX`: any).
    static ALLOWED: AtomicU8 = AtomicU8::new(u8::MAX);
    /// Held while a test narrows [`ALLOWED`], so that two such tests do not interleave.
    static NARROWING: Mutex<()> = Mutex::new(());

    pub(crate) fn allowed() -> Width {
        match ALLOWED.load(Ordering::Relaxed) {
            0 => Width::Baseline,
            1 => Width::Avx2,
            _ => Width::Avx512,
        }
    }

    /// Runs `f` with every `vectorised!` function, on every thread, taking no copy wider
    /// than `width`. Other tests running meanwhile take the narrower copies too, which by
    /// the module's claim changes none of their results.
    pub(crate) fn with_width<T>(width: Width, f: impl FnOnce() -> T) -> T {
        let _only_one = NARROWING.lock().unwrap_or_else(|e| e.into_inner());
        ALLOWED.store(width as u8, Ordering::Relaxed);
        let result = f();
        ALLOWED.store(u8::MAX, Ordering::Relaxed);
        result
    }

    /// The copies this CPU can run, narrowest first.
    pub(crate) fn runnable() -> Vec<Width> {
        [Width::Baseline, Width::Avx2, Width::Avx512]
            .into_iter()
            .filter(|&w| w <= supported())
            .collect()
    }

    vectorised! {
        /// A loop of the kind the macro serves (elementwise, then an ordered sum).
        fn sum_of_scaled_roots(values: &[f64], scale: f64) -> f64 {
            let roots: Vec<f64> = values.iter().map(|v| (v * scale).sqrt() / 3.0).collect();
            roots.iter().sum()
        }
    }

    #[test]
    fn every_copy_gives_the_same_bits() {
        let values: Vec<f64> = (0..1001).map(|i| 1.0 + (i as f64 * 0.37).sin()).collect();
        let expected: f64 = values.iter().map(|v| (v * 1.7).sqrt() / 3.0).sum();
        for width in runnable() {
            let got = with_width(width, || sum_of_scaled_roots(&values, 1.7));
            assert_eq!(got.to_bits(), expected.to_bits(), "{width:?} copy");
        }
    }

    #[test]
    fn a_whole_learn_is_byte_identical_with_every_copy() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/u6c38_n3.json");
        let text = std::fs::read_to_string(path).expect("the shipped 永 set");
        let set = crate::DemoSet::from_json(&text).expect("a valid set");
        let skill_with = |width| {
            let mut skill =
                with_width(width, || crate::learn(&set, &Default::default())).expect("永 learns");
            skill.stats.learn_ms = 0.0;
            skill.to_json()
        };
        let copies = runnable();
        let (&widest_copy, narrower) = copies.split_last().expect("the baseline always runs");
        let widest = skill_with(widest_copy);
        for &width in narrower {
            assert!(
                skill_with(width) == widest,
                "the {width:?} copy changed the skill"
            );
        }
    }
}
