//! The sizes that get their own compiled code, and the macros that dispatch on them.
//!
//! Arms of 1 to 8 joints run code compiled for their exact size ([`Fixed<N>`]: unrolled loops,
//! inline arrays); longer arms run the same source on heap vectors ([`Dynamic`]). A public type
//! holds an enum with one variant per size, chosen once when it is built (from the arm's own
//! variant, [`for_size!`] / [`map_size!`]); each public call matches on it once
//! ([`each_size!`]) and runs the monomorphic code inside.
//!
//! The list of sizes is written in the macros below and nowhere else.
//!
//! [`Fixed<N>`]: crate::model::dim::Fixed
//! [`Dynamic`]: crate::model::dim::Dynamic

/// `enum Name { N1(T<Fixed<1>>), …, N8(T<Fixed<8>>), Dyn(T<Dynamic>) }` for a type alias
/// `T<D: Dim>`.
macro_rules! specialised_enum {
    ($(#[$meta:meta])* $vis:vis enum $name:ident of $alias:ident) => {
        $(#[$meta])*
        // The variants differ in size by design (inline arrays of 1 to 8 joints); boxing them
        // would add an indirection to every access of the 1 kHz path.
        #[allow(clippy::large_enum_variant)]
        $vis enum $name {
            N1($alias<$crate::model::dim::Fixed<1>>),
            N2($alias<$crate::model::dim::Fixed<2>>),
            N3($alias<$crate::model::dim::Fixed<3>>),
            N4($alias<$crate::model::dim::Fixed<4>>),
            N5($alias<$crate::model::dim::Fixed<5>>),
            N6($alias<$crate::model::dim::Fixed<6>>),
            N7($alias<$crate::model::dim::Fixed<7>>),
            N8($alias<$crate::model::dim::Fixed<8>>),
            Dyn($alias<$crate::model::dim::Dynamic>),
        }
    };
}

/// Builds the variant for `n` joints: `$dim` is bound to the dimension value (`Fixed::<N>` or
/// `Dynamic(n)`) inside `$body`.
macro_rules! for_size {
    ($n:expr, $name:path, $dim:ident => $body:expr) => {{
        type Sized_ = $name;
        match $n {
            1 => {
                let $dim = $crate::model::dim::Fixed::<1>;
                Sized_::N1($body)
            }
            2 => {
                let $dim = $crate::model::dim::Fixed::<2>;
                Sized_::N2($body)
            }
            3 => {
                let $dim = $crate::model::dim::Fixed::<3>;
                Sized_::N3($body)
            }
            4 => {
                let $dim = $crate::model::dim::Fixed::<4>;
                Sized_::N4($body)
            }
            5 => {
                let $dim = $crate::model::dim::Fixed::<5>;
                Sized_::N5($body)
            }
            6 => {
                let $dim = $crate::model::dim::Fixed::<6>;
                Sized_::N6($body)
            }
            7 => {
                let $dim = $crate::model::dim::Fixed::<7>;
                Sized_::N7($body)
            }
            8 => {
                let $dim = $crate::model::dim::Fixed::<8>;
                Sized_::N8($body)
            }
            n => {
                let $dim = $crate::model::dim::Dynamic(n);
                Sized_::Dyn($body)
            }
        }
    }};
}

/// Runs `$body` with `$x` bound to the value inside whichever variant `$value` is.
macro_rules! each_size {
    ($value:expr, $name:path, $x:ident => $body:expr) => {
        $crate::model::specialise::each_size!(@arms $value, $name, $x, $body; N1 N2 N3 N4 N5 N6 N7 N8 Dyn)
    };
    (@arms $value:expr, $name:path, $x:ident, $body:expr; $($v:ident)*) => {{
        type Sized_ = $name;
        match $value {
            $(Sized_::$v($x) => $body,)*
        }
    }};
}

/// Maps each variant of `$from` to the same variant of `$to`.
macro_rules! map_size {
    ($value:expr, $from:path => $to:path, $x:ident => $body:expr) => {
        $crate::model::specialise::map_size!(@arms $value, $from, $to, $x, $body; N1 N2 N3 N4 N5 N6 N7 N8 Dyn)
    };
    (@arms $value:expr, $from:path, $to:path, $x:ident, $body:expr; $($v:ident)*) => {{
        type From_ = $from;
        type To_ = $to;
        match $value {
            $(From_::$v($x) => To_::$v($body),)*
        }
    }};
}

/// Runs `$body` on two values of the same size; `$mismatch` when their sizes differ (a caller
/// mixing an arm with another arm's workspace).
macro_rules! each_size_pair {
    (($a:expr, $b:expr), ($ea:path, $eb:path), ($x:ident, $y:ident) => $body:expr, else $mismatch:expr) => {
        $crate::model::specialise::each_size_pair!(@arms ($a, $b), ($ea, $eb), ($x, $y), $body, $mismatch;
            N1 N2 N3 N4 N5 N6 N7 N8 Dyn)
    };
    (@arms ($a:expr, $b:expr), ($ea:path, $eb:path), ($x:ident, $y:ident), $body:expr, $mismatch:expr;
        $($v:ident)*) => {{
        type A_ = $ea;
        type B_ = $eb;
        match ($a, $b) {
            $((A_::$v($x), B_::$v($y)) => $body,)*
            #[allow(unreachable_patterns)]
            _ => $mismatch,
        }
    }};
}

/// [`each_size_pair!`] for three values.
macro_rules! each_size_triple {
    (($a:expr, $b:expr, $c:expr), ($ea:path, $eb:path, $ec:path), ($x:ident, $y:ident, $z:ident) => $body:expr,
        else $mismatch:expr) => {
        $crate::model::specialise::each_size_triple!(@arms ($a, $b, $c), ($ea, $eb, $ec), ($x, $y, $z), $body,
            $mismatch; N1 N2 N3 N4 N5 N6 N7 N8 Dyn)
    };
    (@arms ($a:expr, $b:expr, $c:expr), ($ea:path, $eb:path, $ec:path), ($x:ident, $y:ident, $z:ident),
        $body:expr, $mismatch:expr; $($v:ident)*) => {{
        type A_ = $ea;
        type B_ = $eb;
        type C_ = $ec;
        match ($a, $b, $c) {
            $((A_::$v($x), B_::$v($y), C_::$v($z)) => $body,)*
            #[allow(unreachable_patterns)]
            _ => $mismatch,
        }
    }};
}

pub(crate) use {
    each_size, each_size_pair, each_size_triple, for_size, map_size, specialised_enum,
};

/// What a hot-path call does when handed buffers sized for another arm: a caller bug, reported
/// loudly (as an out-of-bounds index would have been).
#[cold]
#[inline(never)]
#[track_caller]
pub(crate) fn size_mismatch(what: &str, expected: usize) -> ! {
    panic!("{what}: sized for another arm, used with an arm of {expected} links")
}
