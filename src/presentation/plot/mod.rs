//! Figures for reports: the figure model of [`crate::figure`] rendered to SVG or PNG.
//!
//! A [`Figure`] is a title, a caption and a grid of [`Panel`](crate::figure::Panel)s; a panel
//! is an x-y plot of [`Series`](crate::figure::Series) (lines, markers or zero-order-hold
//! staircases), a histogram or a heat map with a colour bar. [`render_svg`] and [`render_png`]
//! draw it with plotters.
//!
//! The renderers are built for simulation output rather than for hand-made data:
//! - long series (10^5-10^6 samples) are reduced by min-max decimation, which keeps the
//!   minimum and the maximum of every x-bucket, so sliding-mode chattering stays visible as a
//!   band instead of aliasing into a random-looking thin line;
//! - NaN and infinite samples (a diverged run) never reach plotters: they are skipped when
//!   ranges are computed, lines are broken at them, and the legend says how many were dropped;
//! - everything is clipped to the axes, because plotters itself draws outside the plotting area
//!   when data leave a caller-given (zoomed) range;
//! - an empty series or panel gives empty axes with a note, not an error.
//!
//! Text uses DejaVu Sans, embedded in the library and registered as `sans-serif` with plotters'
//! `ab_glyph` support, so PNG output needs no system font. SVG output keeps text as `<text>`
//! elements with `font-family="sans-serif"`, which every browser resolves to its default
//! sans-serif face; nothing external is referenced.
//!
//! The parts, in drawing order: `layout` places the title, the caption and the panel cells;
//! `chart` gives each panel its axes (`axes`) and frame; `xy`, `histogram` and `heat_map` draw
//! the content, x-y series after their preparation (`series`, `decimate`, `clip`); `legend`,
//! `text` (font, sizes), `palette` and `context` (errors) serve them all.

mod axes;
mod bitmap;
mod chart;
mod clip;
mod context;
mod decimate;
mod heat_map;
mod histogram;
mod layout;
mod legend;
mod palette;
mod series;
#[cfg(test)]
mod test_data;
mod text;
mod xy;

use plotters::prelude::{IntoDrawingArea, SVGBackend};

use crate::error::Result;
use crate::figure::{Figure, PanelKind, MAX_DIM, MIN_DIM};
use context::{figure_what, output_error, Context};
use layout::draw_figure;

/// Renders `fig` as a self-contained SVG document.
///
/// Text stays text (`font-family="sans-serif"`), so the file is small and searchable and
/// displays with the viewer's default sans-serif font.
pub fn render_svg(fig: &Figure) -> Result<String> {
    validate(fig)?;
    let what = figure_what(fig);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (fig.width, fig.height)).into_drawing_area();
        draw_figure(&root, fig, &what)?;
        root.present().ctx(&what)?;
    }
    Ok(svg)
}

/// Renders `fig` as PNG-encoded bytes (8-bit RGB).
///
/// The image is drawn into memory and encoded there by the `png` crate, without temporary
/// files: plotters only encodes bitmaps when saving to a path, and its encoder (the `image`
/// crate) would compile a JPEG and a BMP codec as well, for 30 s of processor time on every
/// first build, to call this same encoder.
pub fn render_png(fig: &Figure) -> Result<Vec<u8>> {
    validate(fig)?;
    let what = figure_what(fig);
    let rgb = draw_bitmap(fig, &what)?;
    let mut png = Vec::new();
    let mut encoder = png::Encoder::new(&mut png, fig.width, fig.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // Level `Default`, not the fastest: about 25 ms for a report figure instead of 5, for files
    // of a third the size. Each row's filter is chosen by the heuristic (`Adaptive`), starting
    // from `Sub`.
    encoder.set_compression(png::Compression::Default);
    encoder.set_filter(png::FilterType::Sub);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().ctx(&what)?;
    writer.write_image_data(&rgb).ctx(&what)?;
    writer.finish().ctx(&what)?;
    Ok(png)
}

/// Draws `fig` into 8-bit RGB pixels, row-major from the top left.
fn draw_bitmap(fig: &Figure, what: &str) -> Result<Vec<u8>> {
    let (w, h) = (fig.width, fig.height);
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = bitmap::Bitmap::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_figure(&root, fig, what)?;
        root.present().ctx(what)?;
    }
    Ok(rgb)
}

/// Checks what the renderers need of the model: sizes within bounds, ranges finite and
/// increasing (positive on a log axis), series with as many x as y values, rectangular heat
/// maps with one label value per row and column (or none).
fn validate(fig: &Figure) -> Result<()> {
    let what = figure_what(fig);
    for (name, v) in [("width", fig.width), ("height", fig.height)] {
        if !(MIN_DIM..=MAX_DIM).contains(&v) {
            return Err(output_error(
                &what,
                format!("{name} {v} px is outside {MIN_DIM}..={MAX_DIM}"),
            ));
        }
    }
    for (p, panel) in fig.panels.iter().enumerate() {
        let at = |field: &str| format!("panel {} (\"{}\") {field}", p + 1, panel.title);
        let check_range = |r: Option<(f64, f64)>, name: &str| -> Result<()> {
            if let Some((lo, hi)) = r {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(output_error(
                        &what,
                        format!("{} ({lo}, {hi}) must be finite with lo < hi", at(name)),
                    ));
                }
            }
            Ok(())
        };
        check_range(panel.x_range, "x_range")?;
        check_range(panel.y_range, "y_range")?;
        if let (true, Some((lo, _))) = (panel.log_y, panel.y_range) {
            if lo <= 0.0 {
                return Err(output_error(
                    &what,
                    format!("{} starts at {lo}, but a log axis needs > 0", at("y_range")),
                ));
            }
        }
        match &panel.kind {
            PanelKind::Xy { series } => {
                for (s, ser) in series.iter().enumerate() {
                    if ser.x.len() != ser.y.len() {
                        return Err(output_error(
                            &what,
                            format!(
                                "{} has {} x and {} y values",
                                at(&format!("series {} (\"{}\")", s + 1, ser.label)),
                                ser.x.len(),
                                ser.y.len()
                            ),
                        ));
                    }
                }
            }
            PanelKind::Histogram { .. } => {}
            PanelKind::HeatMap {
                x_label_values,
                y_label_values,
                z,
                ..
            } => {
                let cols = z.first().map_or(0, Vec::len);
                if let Some((r, row)) = z.iter().enumerate().find(|(_, row)| row.len() != cols) {
                    return Err(output_error(
                        &what,
                        format!(
                            "{} row {r} has {} cells, row 0 has {cols}",
                            at("z"),
                            row.len()
                        ),
                    ));
                }
                let bad = |labels: &[f64], n: usize| !labels.is_empty() && labels.len() != n;
                if bad(x_label_values, cols) || bad(y_label_values, z.len()) {
                    return Err(output_error(
                        &what,
                        format!(
                            "{}: {} x and {} y label values for a {} x {} grid (rows x columns)",
                            at("heat map"),
                            x_label_values.len(),
                            y_label_values.len(),
                            z.len(),
                            cols
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::test_data::{chattering, demo_figure};
    use super::*;
    use crate::error::Error;
    use crate::figure::{Panel, Series};

    #[test]
    fn svg_of_two_panels_with_long_chattering_series() {
        let svg = render_svg(&demo_figure(100_000)).unwrap();
        assert!(svg.contains("<svg"));
        for text in [
            "PI-SMC step response",
            "reference θ_r",
            "hub angle θ",
            "control u",
            "time t [s]",
            "Nominal plant.",
        ] {
            assert!(svg.contains(text), "missing {text:?}");
        }
        assert!(svg.contains("font-family=\"sans-serif\""));
        assert!(svg.len() < 2_000_000, "SVG is {} bytes", svg.len());
    }

    /// A decoded 8-bit RGB image.
    struct Decoded {
        width: u32,
        height: u32,
        rgb: Vec<u8>,
    }

    impl Decoded {
        fn dimensions(&self) -> (u32, u32) {
            (self.width, self.height)
        }

        fn get_pixel(&self, x: u32, y: u32) -> [u8; 3] {
            let at = (y as usize * self.width as usize + x as usize) * 3;
            [self.rgb[at], self.rgb[at + 1], self.rgb[at + 2]]
        }

        fn into_raw(self) -> Vec<u8> {
            self.rgb
        }
    }

    /// Decodes a PNG of ours, checking the signature and that it is 8-bit RGB.
    fn decode(png: &[u8]) -> Decoded {
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        let mut reader = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .expect("our PNG decodes");
        let mut rgb = vec![0; reader.output_buffer_size()];
        let frame = reader.next_frame(&mut rgb).expect("our PNG decodes");
        assert_eq!(
            (frame.color_type, frame.bit_depth),
            (png::ColorType::Rgb, png::BitDepth::Eight)
        );
        rgb.truncate(frame.buffer_size());
        Decoded {
            width: frame.width,
            height: frame.height,
            rgb,
        }
    }

    /// Position and size of the first SVG `<rect>` filled with `fill`.
    fn svg_rect(svg: &str, fill: &str) -> (u32, u32, u32, u32) {
        let tag = svg
            .split("<rect ")
            .skip(1)
            .find(|t| t.contains(&format!("fill=\"{fill}\"")))
            .unwrap_or_else(|| panic!("no rect filled {fill}"));
        let value = |name: &str| {
            let prefix = format!("{name}=\"");
            let v = tag
                .split_whitespace()
                .find_map(|kv| kv.strip_prefix(prefix.as_str()))
                .and_then(|v| v.split('"').next())
                .unwrap_or_else(|| panic!("rect without {name}"));
            v.parse::<f64>().unwrap() as u32
        };
        (value("x"), value("y"), value("width"), value("height"))
    }

    #[test]
    fn png_has_signature_and_size() {
        let fig = demo_figure(20_000).with_size(900, 700);
        let png = render_png(&fig).unwrap();
        assert_eq!(decode(&png).dimensions(), (900, 700));
        // Flat-colour plots compress well; uncompressed would be 1.9 MB.
        assert!(png.len() < 600_000, "PNG is {} bytes", png.len());
    }

    #[test]
    fn png_decodes_to_the_drawn_pixels() {
        let fig = demo_figure(5_000).with_size(640, 480);
        let drawn = draw_bitmap(&fig, "test").unwrap();
        let decoded = decode(&render_png(&fig).unwrap());
        assert_eq!(decoded.dimensions(), (640, 480));
        assert!(
            decoded.into_raw() == drawn,
            "decoded pixels differ from the drawn ones"
        );
    }

    /// A 1 x 2 heat map of 0 and 1 has a cell at each end of viridis, whose published colours
    /// are #440154 and #FDE725 (the map's first and last entries); the SVG backend says where
    /// the cells are, the decoded PNG must have those colours there.
    #[test]
    fn png_pixels_are_where_the_svg_draws_them() {
        let fig = Figure::new(
            "",
            vec![Panel::heat_map(
                "",
                "a",
                "b",
                vec![],
                vec![],
                vec![vec![0.0, 1.0]],
                "z",
            )],
        )
        .with_size(400, 300);
        let svg = render_svg(&fig).unwrap();
        let png = decode(&render_png(&fig).unwrap());
        assert_eq!(png.dimensions(), (400, 300));
        assert_eq!(png.get_pixel(0, 0), [255, 255, 255], "background");
        assert_eq!(png.get_pixel(399, 299), [255, 255, 255], "background");
        for (fill, rgb) in [("#440154", [68, 1, 84]), ("#FDE725", [253, 231, 37])] {
            let (x, y, w, h) = svg_rect(&svg, fill);
            assert!(w > 4 && h > 4, "cell {fill} is {w} x {h}");
            for (px, py) in [
                (x + w / 2, y + h / 2),
                (x + 2, y + 2),
                (x + w - 2, y + h - 2),
            ] {
                assert_eq!(png.get_pixel(px, py), rgb, "cell {fill} at ({px}, {py})");
            }
        }
    }

    #[test]
    fn nan_series_and_empty_panels_render() {
        let x: Vec<f64> = (0..1000).map(f64::from).collect();
        let mut y: Vec<f64> = x.iter().map(|v| v.sqrt()).collect();
        y[10] = f64::NAN;
        y[500..].iter_mut().for_each(|v| *v = f64::INFINITY);
        let fig = Figure::new(
            "Diverged run",
            vec![
                Panel::xy(
                    "diverged",
                    "t [s]",
                    "x [m]",
                    vec![Series::line("x", x.clone(), y.clone())],
                ),
                Panel::xy("empty", "t [s]", "x [m]", vec![]),
                Panel::xy(
                    "empty series",
                    "t [s]",
                    "x [m]",
                    vec![Series::line("nothing", vec![], vec![])],
                ),
                Panel::xy(
                    "all NaN",
                    "t [s]",
                    "x [m]",
                    vec![Series::points("nan", vec![f64::NAN; 3], vec![f64::NAN; 3])],
                ),
                Panel::xy(
                    "constant",
                    "t [s]",
                    "x [m]",
                    vec![Series::line("c", vec![1.0; 5], vec![2.5; 5])],
                ),
                Panel::histogram("empty histogram", "x", "none", vec![], 10),
                Panel::heat_map("empty map", "a", "b", vec![], vec![], vec![], "J"),
            ],
        )
        .with_columns(2);
        let svg = render_svg(&fig).unwrap();
        assert!(svg.contains("[500 non-finite]") || svg.contains("[501 non-finite]"));
        assert!(svg.contains("no data"));
        render_png(&fig).unwrap();
        // No figure without panels is an error either.
        render_svg(&Figure::new("nothing", vec![])).unwrap();
    }

    #[test]
    fn histogram_and_heat_map_render() {
        let values: Vec<f64> = (0..5000)
            .map(|i| ((i * 37 % 1000) as f64 / 1000.0 - 0.5) * 0.02)
            .chain([f64::NAN])
            .collect();
        let xs: Vec<f64> = (0..12).map(|i| 0.5 + 0.1 * i as f64).collect();
        let ys: Vec<f64> = (0..8).map(|i| 1e-3 * f64::from(i)).collect();
        let mut z: Vec<Vec<f64>> = ys
            .iter()
            .map(|y| xs.iter().map(|x| x * x + 100.0 * y).collect())
            .collect();
        z[3][4] = f64::NAN;
        let fig = Figure::new(
            "Robustness sweep",
            vec![
                Panel::histogram("Tracking error", "RMS error e [rad]", "runs", values, 30),
                Panel::heat_map(
                    "Cost",
                    "mass ratio [-]",
                    "friction [N m s]",
                    xs,
                    ys,
                    z,
                    "J [-]",
                ),
            ],
        )
        .with_columns(2)
        .with_size(1200, 500);
        let svg = render_svg(&fig).unwrap();
        assert!(svg.contains("runs [1 non-finite] (n = 5000)"));
        assert!(svg.contains("grey: no value"));
        assert!(svg.contains("<rect"));
        assert_eq!(decode(&render_png(&fig).unwrap()).dimensions(), (1200, 500));
    }

    #[test]
    fn zoom_log_and_scatter_render() {
        let (t, u) = chattering(50_000);
        let positive: Vec<f64> = t.iter().map(|t| (-t).exp() * 1e-2).collect();
        let fig = Figure::new(
            "Zoom",
            vec![
                Panel::xy(
                    "zoom",
                    "t [s]",
                    "u [V]",
                    vec![Series::step("u", t.clone(), u)],
                )
                .with_x_range(1.0, 1.01)
                .with_y_range(-0.5, 0.5),
                Panel::xy(
                    "log",
                    "t [s]",
                    "|e| [rad]",
                    vec![Series::line("|e|", t.clone(), positive)],
                )
                .with_log_y(),
                Panel::xy(
                    "scatter",
                    "a [-]",
                    "b [-]",
                    vec![Series::points(
                        "runs",
                        (0..300).map(|i| f64::from(i * 7 % 300)).collect(),
                        (0..300).map(|i| f64::from(i).sin()).collect(),
                    )],
                ),
            ],
        );
        let svg = render_svg(&fig).unwrap();
        // One style per log axis: 1e-4 beside 1e-3, never beside 0.001.
        assert!(
            svg.contains(">\n1e-4\n<")
                && svg.contains(">\n1e-3\n<")
                && !svg.contains(">\n0.001\n<"),
            "log ticks"
        );
        render_png(&fig).unwrap();
    }

    #[test]
    fn invalid_input_is_an_output_error() {
        let bad_len = Figure::new(
            "bad",
            vec![Panel::xy(
                "p",
                "x",
                "y",
                vec![Series::line("s", vec![1.0, 2.0], vec![1.0])],
            )],
        );
        assert!(matches!(render_svg(&bad_len), Err(Error::Output { .. })));
        let bad_range = Figure::new(
            "bad",
            vec![Panel::xy("p", "x", "y", vec![]).with_x_range(1.0, 1.0)],
        );
        assert!(matches!(render_png(&bad_range), Err(Error::Output { .. })));
        let bad_log = Figure::new(
            "bad",
            vec![Panel::xy("p", "x", "y", vec![])
                .with_log_y()
                .with_y_range(0.0, 1.0)],
        );
        assert!(render_svg(&bad_log).is_err());
        let ragged = Figure::new(
            "bad",
            vec![Panel::heat_map(
                "h",
                "x",
                "y",
                vec![],
                vec![],
                vec![vec![1.0], vec![]],
                "z",
            )],
        );
        assert!(render_svg(&ragged).is_err());
        assert!(render_svg(&demo_figure(10).with_size(10, 10)).is_err());
        let crowded =
            Figure::new("many", vec![Panel::xy("p", "x", "y", vec![]); 30]).with_size(600, 600);
        let err = render_svg(&crowded).unwrap_err().to_string();
        assert!(err.contains("30 panels"), "{err}");
    }
}
