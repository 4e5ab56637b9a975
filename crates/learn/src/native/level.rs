//! Which instruction-set build of the native passes runs: the baseline one, AVX2 or AVX-512,
//! chosen at run time from the CPU, or forced ([`set_level`], or `SAFESWIM_NATIVE_LEVEL` =
//! `scalar`/`avx2`/`avx512` in the environment, read once).
//!
//! Every level gives the same bits: the passes are one generic body compiled once per level,
//! using plain `f32` `·`/`+`/`÷`/`sqrt` only (Rust never contracts `a·b + c` into an FMA, and
//! nothing here calls `mul_add`), every reduction is written as a fixed number of partial sums
//! added in a fixed order (never the compiler's choice of lanes), and `exp`, `tanh`, `erf` are
//! polynomials instead of libm calls (glibc's `expf` picks its own FMA variant by CPU). The
//! matrix products go to `gemm`, which picks its kernel by CPU itself, whatever the level here;
//! see docs/decisions.md ("Dispatch levels").

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::OnceLock;

/// An instruction-set build of the native passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// The baseline target (SSE2 on x86-64).
    Scalar,
    /// AVX2 and FMA (256-bit vectors).
    Avx2,
    /// AVX-512 F/BW/DQ/VL (512-bit vectors).
    Avx512,
}

impl Level {
    fn code(self) -> u8 {
        match self {
            Level::Scalar => 1,
            Level::Avx2 => 2,
            Level::Avx512 => 3,
        }
    }

    fn of_code(c: u8) -> Option<Level> {
        match c {
            1 => Some(Level::Scalar),
            2 => Some(Level::Avx2),
            3 => Some(Level::Avx512),
            _ => None,
        }
    }

    /// The level named `s` (`scalar`, `avx2`, `avx512`).
    pub fn parse(s: &str) -> Option<Level> {
        match s.trim().to_ascii_lowercase().as_str() {
            "scalar" => Some(Level::Scalar),
            "avx2" => Some(Level::Avx2),
            "avx512" => Some(Level::Avx512),
            _ => None,
        }
    }

    /// Whether this CPU can run the level.
    pub fn available(self) -> bool {
        match self {
            Level::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => {
                Level::Avx2.available()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// The levels this CPU can run, lowest first.
pub fn available_levels() -> Vec<Level> {
    [Level::Scalar, Level::Avx2, Level::Avx512].into_iter().filter(|l| l.available()).collect()
}

/// 0: not forced.
static FORCED: AtomicU8 = AtomicU8::new(0);

/// The highest level the CPU runs, unless `SAFESWIM_NATIVE_LEVEL` names another it runs.
fn default_level() -> Level {
    static DEFAULT: OnceLock<Level> = OnceLock::new();
    *DEFAULT.get_or_init(|| {
        let best = *available_levels().last().expect("scalar is always available");
        match std::env::var("SAFESWIM_NATIVE_LEVEL").ok().as_deref().and_then(Level::parse) {
            Some(l) if l.available() => l,
            _ => best,
        }
    })
}

/// Forces `level` for every later pass in this process (all threads), or with `None` goes back
/// to the default. Fails, changing nothing, when the CPU cannot run it.
pub fn set_level(level: Option<Level>) -> Result<(), String> {
    match level {
        Some(l) if !l.available() => Err(format!("this CPU cannot run the {l:?} level")),
        Some(l) => {
            FORCED.store(l.code(), Ordering::Relaxed);
            Ok(())
        }
        None => {
            FORCED.store(0, Ordering::Relaxed);
            Ok(())
        }
    }
}

/// The level the passes run at now.
#[inline]
pub fn level() -> Level {
    Level::of_code(FORCED.load(Ordering::Relaxed)).unwrap_or_else(default_level)
}
