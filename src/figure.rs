//! What a figure shows, as data: a title, a caption and a grid of panels, each an x-y plot of
//! series, a histogram or a heat map.
//!
//! Studies describe their figures with these types; [`crate::presentation::plot`] draws them
//! (SVG and PNG) and [`crate::presentation::report`] places them in pages. The model holds no
//! drawing code, so the layers that compute results need not depend on the one that renders.

/// Smallest accepted figure width or height, in pixels.
pub const MIN_DIM: u32 = 120;
/// Largest accepted figure width or height, in pixels (an 8k x 8k RGB buffer is 192 MiB).
pub const MAX_DIM: u32 = 8192;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesKind {
    /// Straight segments between samples.
    #[default]
    Line,
    /// A marker at each sample, no connecting line (scatter plots).
    Points,
    /// Zero-order-hold staircase: each value holds until the next sample, as a sampled-data
    /// controller's output does.
    Step,
}

/// One data series of an x-y panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// Abscissae, usually time; for lines they should be non-decreasing.
    pub x: Vec<f64>,
    /// Ordinates, same length as `x`.
    pub y: Vec<f64>,
    /// Line, markers or staircase.
    pub kind: SeriesKind,
    /// Palette index (wraps around); `None` uses the series' position in its panel.
    pub color: Option<usize>,
    /// Dashed line, e.g. for a reference signal. A path too long to dash economically (a
    /// chattering signal) is drawn solid, because every dash is a separate SVG element.
    pub dashed: bool,
}

impl Series {
    /// A solid line series.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            ..Self::default()
        }
    }

    /// A marker-only series.
    pub fn points(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            kind: SeriesKind::Points,
            ..Self::line(label, x, y)
        }
    }

    /// A zero-order-hold staircase series.
    pub fn step(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            kind: SeriesKind::Step,
            ..Self::line(label, x, y)
        }
    }

    /// Sets the palette index.
    pub fn with_color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }

    /// Draws the series dashed.
    pub fn with_dashes(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// What a panel shows.
#[derive(Debug, Clone, PartialEq)]
pub enum PanelKind {
    /// Line, marker and staircase series on shared axes.
    Xy {
        /// The series, drawn in order (later ones on top).
        series: Vec<Series>,
    },
    /// A histogram of `values`.
    Histogram {
        /// Legend text for the bars (the sample count is appended).
        label: String,
        /// The samples; non-finite ones are counted in the legend and otherwise ignored.
        values: Vec<f64>,
        /// Number of equal-width bins over the finite values' range; 0 picks the square root
        /// of the sample count (between 5 and 100).
        bins: usize,
    },
    /// A grid of values drawn as coloured cells with a colour bar.
    HeatMap {
        /// Value of each column, used as x tick labels; empty numbers the columns 0, 1, ...
        x_label_values: Vec<f64>,
        /// Value of each row, used as y tick labels; empty numbers the rows.
        y_label_values: Vec<f64>,
        /// Cell values, `z[row][col]` with row 0 at the bottom; NaN cells are grey.
        z: Vec<Vec<f64>>,
        /// Colour-bar label, with units.
        z_label: String,
    },
}

/// One set of axes with a title.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel title, drawn above the axes.
    pub title: String,
    /// X-axis label with units, e.g. `time t [s]`.
    pub x_label: String,
    /// Y-axis label with units.
    pub y_label: String,
    /// The content.
    pub kind: PanelKind,
    /// Fixed x range (zoom); `None` fits the data with 5 % padding. Ignored by heat maps.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data visible in the x range. Ignored by heat maps.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic y axis; values <= 0 are not drawn. Ignored by heat maps.
    pub log_y: bool,
}

impl Panel {
    /// An x-y panel.
    pub fn xy(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            kind: PanelKind::Xy { series },
            x_range: None,
            y_range: None,
            log_y: false,
        }
    }

    /// A histogram panel; the y axis is labelled `count`.
    pub fn histogram(
        title: impl Into<String>,
        x_label: impl Into<String>,
        label: impl Into<String>,
        values: Vec<f64>,
        bins: usize,
    ) -> Self {
        Self {
            y_label: "count".into(),
            kind: PanelKind::Histogram {
                label: label.into(),
                values,
                bins,
            },
            ..Self::xy(title, x_label, "", Vec::new())
        }
    }

    /// A heat-map panel.
    pub fn heat_map(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        x_label_values: Vec<f64>,
        y_label_values: Vec<f64>,
        z: Vec<Vec<f64>>,
        z_label: impl Into<String>,
    ) -> Self {
        Self {
            kind: PanelKind::HeatMap {
                x_label_values,
                y_label_values,
                z,
                z_label: z_label.into(),
            },
            ..Self::xy(title, x_label, y_label, Vec::new())
        }
    }

    /// Fixes the x range.
    pub fn with_x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fixes the y range.
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Fixes the y range to that of the finite values of `y` with head room above them for
    /// the legend (45 % of their span, 5 % below): for zoom panels, whose switching band fills
    /// every corner. Unchanged if `y` has no finite value.
    pub fn with_legend_headroom(self, y: &[f64]) -> Self {
        let finite = || y.iter().copied().filter(|v| v.is_finite());
        let lo = finite().fold(f64::INFINITY, f64::min);
        let hi = finite().fold(f64::NEG_INFINITY, f64::max);
        if !(lo.is_finite() && hi.is_finite()) {
            return self;
        }
        let span = (hi - lo).max(1e-12 * hi.abs().max(1e-12));
        self.with_y_range(lo - 0.05 * span, hi + 0.45 * span)
    }

    /// Uses a logarithmic y axis.
    pub fn with_log_y(mut self) -> Self {
        self.log_y = true;
        self
    }
}

/// A titled, captioned grid of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Figure title, drawn at the top.
    pub title: String,
    /// Caption, wrapped to the figure width under the panels; `\n` starts a new paragraph.
    pub caption: String,
    /// Panels in row-major order.
    pub panels: Vec<Panel>,
    /// Panels per row; 0 or 1 stacks them vertically.
    pub columns: usize,
    /// Width in pixels (SVG user units).
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Figure {
    /// A stacked figure, 1000 pixels wide with 320 pixels per panel plus title and caption.
    pub fn new(title: impl Into<String>, panels: Vec<Panel>) -> Self {
        let rows = panels.len().max(1) as u32;
        Self {
            title: title.into(),
            caption: String::new(),
            panels,
            columns: 1,
            width: 1000,
            height: (100 + 320 * rows).min(MAX_DIM),
        }
    }

    /// Sets the caption.
    pub fn with_caption(mut self, caption: impl Into<String>) -> Self {
        self.caption = caption.into();
        self
    }

    /// Arranges the panels in `columns` columns.
    pub fn with_columns(mut self, columns: usize) -> Self {
        self.columns = columns;
        self
    }

    /// Sets the size in pixels.
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }
}

/// One rendered figure.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// File stem.
    pub stem: &'static str,
    /// Title.
    pub title: String,
    /// SVG document.
    pub svg: String,
    /// PNG bytes.
    pub png: Vec<u8>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_headroom_puts_the_data_in_the_lower_two_thirds() {
        let p = Panel::xy("", "", "", Vec::new()).with_legend_headroom(&[0.5, f64::NAN, 1.5]);
        let (lo, hi) = p.y_range.unwrap();
        assert!(
            (lo - 0.45).abs() < 1e-15 && (hi - 1.95).abs() < 1e-15,
            "{lo} {hi}"
        );
        // The data's top at (1.5 - 0.45) / (1.95 - 0.45) = 70 % of the height: the upper
        // 30 % is free for the legend.
        assert!(((1.5 - lo) / (hi - lo) - 0.7).abs() < 1e-12);
        // A constant signal still gets a range; no finite value leaves the range as it was.
        let (lo, hi) = Panel::xy("", "", "", Vec::new())
            .with_legend_headroom(&[2.0, 2.0])
            .y_range
            .unwrap();
        assert!(lo < 2.0 && hi > 2.0);
        let p = Panel::xy("", "", "", Vec::new()).with_legend_headroom(&[f64::NAN]);
        assert_eq!(p.y_range, None);
    }
}
