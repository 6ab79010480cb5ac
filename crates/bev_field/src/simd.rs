//! Runtime CPU dispatch: wheels target baseline x86-64 (SSE2), so hot loops are compiled twice,
//! once as-is and once with AVX2 + FMA enabled, and the wider version is chosen at run time when
//! the CPU has it. Both run the same Rust code in the same order (LLVM does not contract a * b + c
//! into FMA without fast-math), so results do not depend on the CPU.

/// `multiversion!(fn name(args) -> ret { body })` defines `name` dispatching to an AVX2 copy.
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn generic($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                unsafe fn wide($($arg: $ty),*) $(-> $ret)? { generic($($arg),*) }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: the CPU supports the features `wide` was compiled for.
                    return unsafe { wide($($arg),*) };
                }
            }
            generic($($arg),*)
        }
    };
}

pub(crate) use multiversion;
