//! The min/max envelope of a series fed one sample at a time, in fixed memory: what a figure
//! draws of a run of any length.

/// Most buckets an [`Envelope`] holds; when they fill, neighbours are merged in pairs.
///
/// 1,600 buckets give at most 3,202 points (two per bucket and both ends), more than the pixel
/// columns of any figure and fewer than the renderer's own decimation budget, so the renderer
/// draws the envelope as it is.
pub const MAX_BUCKETS: usize = 1600;

/// A kept sample: its index in the series, x and y.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    i: usize,
    x: f64,
    y: f64,
}

/// The samples a bucket keeps: those of smallest and largest finite y (the earliest on ties)
/// and the first with a non-finite x or y (a line break).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Bucket {
    min: Option<Point>,
    max: Option<Point>,
    gap: Option<Point>,
}

impl Bucket {
    #[inline(always)]
    fn add(&mut self, p: Point) {
        if p.x.is_finite() && p.y.is_finite() {
            if self.min.is_none_or(|m| p.y < m.y) {
                self.min = Some(p);
            }
            if self.max.is_none_or(|m| p.y > m.y) {
                self.max = Some(p);
            }
        } else if self.gap.is_none() {
            self.gap = Some(p);
        }
    }

    /// The bucket of `self`'s samples followed by `later`'s: what [`add`](Self::add) of all of
    /// them in order gives.
    fn merged(self, later: Self) -> Self {
        let pick = |a: Option<Point>, b: Option<Point>, better: fn(f64, f64) -> bool| match (a, b) {
            (Some(a), Some(b)) if better(b.y, a.y) => Some(b),
            (Some(a), _) => Some(a),
            (None, b) => b,
        };
        Self {
            min: pick(self.min, later.min, |b, a| b < a),
            max: pick(self.max, later.max, |b, a| b > a),
            gap: self.gap.or(later.gap),
        }
    }

    /// The kept samples in their order, without repeats.
    fn points(&self) -> impl Iterator<Item = Point> {
        let mut p = [self.min, self.max, self.gap];
        p.sort_by_key(|p| p.map_or(usize::MAX, |p| p.i));
        let mut last = None;
        p.into_iter().flatten().filter(move |q| {
            let new = last != Some(q.i);
            last = Some(q.i);
            new
        })
    }
}

/// A series reduced, as it is fed, to the min/max envelope of consecutive buckets of equal
/// numbers of samples, in fixed memory ([`MAX_BUCKETS`]).
///
/// Buckets start one sample wide; when [`MAX_BUCKETS`] are full, neighbours merge in pairs
/// and the width doubles, so a series of n samples ends with buckets of the least power of
/// two that keeps their number at most [`MAX_BUCKETS`]. The points ([`Envelope::points`]) are
/// a subsequence of the series: the first and last samples and each bucket's extremes and first
/// break, so both ends, the global finite extremes, the band of a chattering signal and
/// every gap (at bucket resolution) survive. A series of at most [`MAX_BUCKETS`] samples is kept
/// whole. The result depends only on the samples fed, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    buckets: Vec<Bucket>,
    current: Bucket,
    width: usize,
    count: usize,
    first: Option<Point>,
    last: Option<Point>,
}

impl Default for Envelope {
    fn default() -> Self {
        Self::new()
    }
}

impl Envelope {
    /// An empty envelope.
    pub fn new() -> Self {
        Self {
            buckets: Vec::with_capacity(MAX_BUCKETS),
            current: Bucket::default(),
            width: 1,
            count: 0,
            first: None,
            last: None,
        }
    }

    /// Adds the next sample.
    #[inline]
    pub fn push(&mut self, x: f64, y: f64) {
        let p = Point {
            i: self.count,
            x,
            y,
        };
        if self.first.is_none() {
            self.first = Some(p);
        }
        self.last = Some(p);
        self.current.add(p);
        self.count += 1;
        if self.count.is_multiple_of(self.width) {
            self.close_bucket();
        }
    }

    #[cold]
    fn close_bucket(&mut self) {
        self.buckets.push(std::mem::take(&mut self.current));
        if self.buckets.len() == MAX_BUCKETS {
            // MAX_BUCKETS is even: the pairs are the buckets of twice the width, and the next
            // sample starts one.
            for j in 0..MAX_BUCKETS / 2 {
                self.buckets[j] = self.buckets[2 * j].merged(self.buckets[2 * j + 1]);
            }
            self.buckets.truncate(MAX_BUCKETS / 2);
            self.width *= 2;
        }
    }

    /// Number of samples fed.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether no sample was fed.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Samples per bucket.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Capacity of the bucket buffer (fixed: a test checks that it never grows).
    pub fn capacity(&self) -> usize {
        self.buckets.capacity()
    }

    /// The kept samples, in order: `(x, y)`.
    pub fn points(&self) -> (Vec<f64>, Vec<f64>) {
        let mut kept: Vec<Point> = Vec::with_capacity(3 * self.buckets.len() + 5);
        let mut keep = |p: Point| {
            if kept.last().is_none_or(|q| p.i > q.i) {
                kept.push(p);
            }
        };
        if let Some(p) = self.first {
            keep(p);
        }
        for b in self.buckets.iter().chain(std::iter::once(&self.current)) {
            for p in b.points() {
                keep(p);
            }
        }
        if let Some(p) = self.last {
            keep(p);
        }
        (
            kept.iter().map(|p| p.x).collect(),
            kept.iter().map(|p| p.y).collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The envelope fed sample by sample equals one computed from the whole series by a
    /// direct, second algorithm: buckets of the final width, each's first minimum, first
    /// maximum and first break, with both ends.
    fn direct(x: &[f64], y: &[f64], width: usize) -> (Vec<f64>, Vec<f64>) {
        let n = x.len();
        let mut idx = vec![0, n - 1];
        for start in (0..n).step_by(width) {
            let end = (start + width).min(n);
            let fin: Vec<usize> = (start..end)
                .filter(|&i| x[i].is_finite() && y[i].is_finite())
                .collect();
            if let Some(&m) = fin
                .iter()
                .min_by(|&&a, &&b| y[a].total_cmp(&y[b]).then(a.cmp(&b)))
            {
                idx.push(m);
            }
            if let Some(&m) = fin
                .iter()
                .max_by(|&&a, &&b| y[a].total_cmp(&y[b]).then(b.cmp(&a)))
            {
                idx.push(m);
            }
            if let Some(g) = (start..end).find(|&i| !(x[i].is_finite() && y[i].is_finite())) {
                idx.push(g);
            }
        }
        idx.sort_unstable();
        idx.dedup();
        (
            idx.iter().map(|&i| x[i]).collect(),
            idx.iter().map(|&i| y[i]).collect(),
        )
    }

    fn series(n: usize) -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let y = (0..n)
            .map(|k| {
                let v = ((k * 7919) % 1013) as f64 - 500.0;
                if k % 997 == 3 {
                    f64::NAN
                } else {
                    v
                }
            })
            .collect();
        (x, y)
    }

    fn same(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(p, q)| p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan()))
    }

    #[test]
    fn the_streamed_envelope_is_the_direct_one_at_its_final_width() {
        for n in [
            1,
            2,
            5,
            MAX_BUCKETS,
            MAX_BUCKETS + 1,
            3 * MAX_BUCKETS + 7,
            100_003,
        ] {
            let (x, y) = series(n);
            let mut e = Envelope::new();
            for (a, b) in x.iter().zip(&y) {
                e.push(*a, *b);
            }
            let (ex, ey) = e.points();
            let (dx, dy) = direct(&x, &y, e.width());
            assert!(
                same(&ex, &dx) && same(&ey, &dy),
                "n = {n}, width {}",
                e.width()
            );
            assert!(ex.len() <= 3 * MAX_BUCKETS + 2, "n = {n}: {}", ex.len());
            assert!(n.div_ceil(e.width()) <= MAX_BUCKETS, "n = {n}");
            assert_eq!(e.capacity(), MAX_BUCKETS, "the buffer never grows");
        }
    }

    #[test]
    fn a_short_series_is_kept_whole() {
        let (x, y) = series(MAX_BUCKETS);
        let mut e = Envelope::new();
        for (a, b) in x.iter().zip(&y) {
            e.push(*a, *b);
        }
        let (ex, ey) = e.points();
        assert!(same(&ex, &x) && same(&ey, &y));
        assert_eq!(Envelope::new().points(), (vec![], vec![]));
    }
}
