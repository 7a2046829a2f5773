//! One exact ZOH step of a simulated plant, `x <- Ad x + bd u`: the arithmetic every loop
//! (the paper's and the rig's, on arrays or on slices) shares, so that all give the same bits.
//!
//! Each row is `((Ad_i0 x_0 + Ad_i1 x_1) + ...) + bd_i u`. u comes last because it is the last
//! input ready: `Ad x` is formed while the controller computes u, and only one multiply-add per
//! row waits for it. Column by column, the rows advance together (a vector operation per
//! column), which changes no rounding: every row sees its terms in the same order.

use crate::linalg::Discrete;

/// The plant's ZOH matrices as arrays of a size known at compile time, `Ad` by columns.
#[derive(Clone, Copy)]
pub(crate) struct Zoh<const N: usize> {
    /// Column j of `Ad`.
    columns: [[f64; N]; N],
    bd: [f64; N],
}

impl<const N: usize> Zoh<N> {
    /// The arrays of `d`, which must have `N` states (the callers dispatch on its size).
    pub(crate) fn new(d: &Discrete) -> Self {
        let mut columns = [[0.0; N]; N];
        let mut bd = [0.0; N];
        for (j, column) in columns.iter_mut().enumerate() {
            for (i, a) in column.iter_mut().enumerate() {
                *a = d.ad[(i, j)];
            }
        }
        for (i, b) in bd.iter_mut().enumerate() {
            *b = d.bd[i];
        }
        Self { columns, bd }
    }

    /// `Ad x + bd u`, in the order of the module documentation.
    #[inline(always)]
    pub(crate) fn next(&self, x: &[f64; N], u: f64) -> [f64; N] {
        combine(self.columns.iter(), &self.bd, x, u)
    }
}

/// `sum_j column_j x_j + bd u`, the columns in order, in the order of the module documentation
/// (`Ad` has `N` columns: the iterator must yield them all).
#[inline(always)]
fn combine<'c, const N: usize>(
    mut columns: impl Iterator<Item = &'c [f64; N]>,
    bd: &[f64; N],
    x: &[f64; N],
    u: f64,
) -> [f64; N] {
    let mut next = match columns.next() {
        Some(first) => first.map(|a| a * x[0]),
        None => [0.0; N],
    };
    for (column, xj) in columns.zip(x.iter().skip(1)) {
        for (out, a) in next.iter_mut().zip(column) {
            *out += a * xj;
        }
    }
    for (out, b) in next.iter_mut().zip(bd) {
        *out += b * u;
    }
    next
}

impl<const N: usize> std::fmt::Debug for Zoh<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Zoh")
            .field("bd", &self.bd)
            .finish_non_exhaustive()
    }
}

/// `out = Ad x + bd u` on slices, `ad` being `Ad` by columns (nalgebra's storage), in the order
/// of the module documentation.
///
/// Dispatched on the size to [`propagate_fixed`], whose arrays of known length the compiler
/// keeps in registers and vectorises (a loop on slices reloads and stores every row at every
/// column: 40 % of a step of the rig's 14-state benchmark); both give the same bits.
#[inline(always)]
pub(crate) fn propagate(ad: &[f64], bd: &[f64], x: &[f64], u: f64, out: &mut [f64]) {
    macro_rules! fixed {
        ($($k:literal)*) => {
            match x.len() {
                $($k if propagate_fixed::<$k>(ad, bd, x, u, out) => return,)*
                _ => {}
            }
        };
    }
    fixed!(2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24);
    let n = x.len();
    for (o, a) in out.iter_mut().zip(&ad[..n]) {
        *o = a * x[0];
    }
    for (j, xj) in x.iter().enumerate().skip(1) {
        for (o, a) in out.iter_mut().zip(&ad[j * n..(j + 1) * n]) {
            *o += a * xj;
        }
    }
    for (o, b) in out.iter_mut().zip(bd) {
        *o += b * u;
    }
}

/// [`propagate`] for `N` states; false (and nothing written) if a slice is not of that size.
#[inline(always)]
fn propagate_fixed<const N: usize>(
    ad: &[f64],
    bd: &[f64],
    x: &[f64],
    u: f64,
    out: &mut [f64],
) -> bool {
    let (Ok(x), Ok(bd), Ok(out)) = (
        <&[f64; N]>::try_from(x),
        <&[f64; N]>::try_from(bd),
        <&mut [f64; N]>::try_from(out),
    ) else {
        return false;
    };
    if ad.len() != N * N {
        return false;
    }
    let columns = ad
        .chunks_exact(N)
        .filter_map(|c| <&[f64; N]>::try_from(c).ok());
    *out = combine(columns, bd, x, u);
    true
}
