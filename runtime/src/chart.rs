//! A small SVG chart: several series, lines or markers, linear or logarithmic axes (the
//! log axes are why it is not [`crate::plot`], which stacks linear panels). Used by
//! `ked modes` (frequencies against crank angle) and `ked study` (error against time).

use std::fmt::Write as _;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    Solid,
    Dashed,
    /// Markers only.
    Markers,
}

#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub stroke: Stroke,
    /// Index into the palette.
    pub color: usize,
}

#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    /// Fixed x range; `None`: from the data.
    pub x_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
}

const PALETTE: [&str; 8] = ["#1f5fbf", "#d6442d", "#2a9d3f", "#8e44ad", "#e08e0b", "#16a0a0", "#7f7f7f", "#b5651d"];

/// One axis: data range, linear or log, mapped onto pixels [p0, p1].
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    p0: f64,
    p1: f64,
}

impl Axis {
    fn new(values: impl Iterator<Item = f64>, log: bool, fixed: Option<(f64, f64)>, p0: f64, p1: f64) -> Axis {
        let (mut lo, mut hi) = fixed.unwrap_or_else(|| {
            values
                .filter(|v| v.is_finite() && (!log || *v > 0.0))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
        });
        // No finite data (lo = +∞, hi = −∞): a default range.
        if lo > hi {
            (lo, hi) = if log { (0.1, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            (lo, hi) = (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0)));
        } else if fixed.is_none() {
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
            (lo, hi) = (lo - pad, hi + pad);
        }
        Axis { lo, hi, log, p0, p1 }
    }

    fn at(&self, v: f64) -> f64 {
        let f = if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        self.p0 + f * (self.p1 - self.p0)
    }

    /// Tick values: decades on a log axis, about six round steps on a linear one.
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (a, b) = (self.lo.log10().round() as i32, self.hi.log10().round() as i32);
            return (a..=b).map(|e| 10f64.powi(e)).collect();
        }
        let raw = (self.hi - self.lo) / 6.0;
        let mag = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|f| f * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
        let first = (self.lo / step).ceil() as i64;
        let last = (self.hi / step).floor() as i64;
        (first..=last).map(|i| i as f64 * step).collect()
    }

    fn label(&self, v: f64) -> String {
        if self.log {
            format!("1e{}", v.log10().round() as i32)
        } else {
            let s = format!("{v:.3}");
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        }
    }
}

impl Chart {
    pub fn svg(&self) -> String {
        let (w, h, ml, mr, mt, mb) = (820.0, 480.0, 80.0, 230.0, 40.0, 50.0);
        let all = || self.series.iter().flat_map(|s| s.points.iter());
        let x = Axis::new(all().map(|p| p.0), self.log_x, self.x_range, ml, w - mr);
        let y = Axis::new(all().map(|p| p.1), self.log_y, None, h - mb, mt);
        let mut s = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
             <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
             <text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
            (ml + w - mr) / 2.0,
            escape(&self.title)
        );
        for t in x.ticks() {
            let px = x.at(t);
            let _ = writeln!(
                s,
                "<line x1=\"{px:.1}\" y1=\"{mt}\" x2=\"{px:.1}\" y2=\"{}\" stroke=\"#ddd\"/><text x=\"{px:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                h - mb,
                h - mb + 16.0,
                x.label(t)
            );
        }
        for t in y.ticks() {
            let py = y.at(t);
            let _ = writeln!(
                s,
                "<line x1=\"{ml}\" y1=\"{py:.1}\" x2=\"{}\" y2=\"{py:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                w - mr,
                ml - 6.0,
                py + 4.0,
                y.label(t)
            );
        }
        let _ = writeln!(
            s,
            "<rect x=\"{ml}\" y=\"{mt}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>",
            w - mr - ml,
            h - mb - mt
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            (ml + w - mr) / 2.0,
            h - 12.0,
            escape(&self.x_label)
        );
        let _ = writeln!(
            s,
            "<text transform=\"translate(18,{}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
            (mt + h - mb) / 2.0,
            escape(&self.y_label)
        );
        let inside = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!self.log_x || p.0 > 0.0) && (!self.log_y || p.1 > 0.0);
        for (i, series) in self.series.iter().enumerate() {
            let color = PALETTE[series.color % PALETTE.len()];
            let pts: Vec<(f64, f64)> = series.points.iter().filter(inside).map(|p| (x.at(p.0), y.at(p.1))).collect();
            match series.stroke {
                Stroke::Markers => {
                    for (px, py) in &pts {
                        let _ = writeln!(s, "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"3.5\" fill=\"none\" stroke=\"{color}\"/>");
                    }
                }
                stroke => {
                    let dash = if stroke == Stroke::Dashed { " stroke-dasharray=\"6 4\"" } else { "" };
                    let path: Vec<String> = pts.iter().map(|(px, py)| format!("{px:.1},{py:.1}")).collect();
                    let _ = writeln!(
                        s,
                        "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"1.5\"{dash} points=\"{}\"/>",
                        path.join(" ")
                    );
                }
            }
            let ly = mt + 10.0 + 16.0 * i as f64;
            let lx = w - mr + 12.0;
            let mark = match series.stroke {
                Stroke::Markers => format!(
                    "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3.5\" fill=\"none\" stroke=\"{color}\"/>",
                    lx + 10.0,
                    ly - 4.0
                ),
                Stroke::Dashed => format!(
                    "<line x1=\"{lx}\" y1=\"{0:.1}\" x2=\"{1}\" y2=\"{0:.1}\" stroke=\"{color}\" stroke-dasharray=\"6 4\"/>",
                    ly - 4.0,
                    lx + 20.0
                ),
                Stroke::Solid => format!(
                    "<line x1=\"{lx}\" y1=\"{0:.1}\" x2=\"{1}\" y2=\"{0:.1}\" stroke=\"{color}\"/>",
                    ly - 4.0,
                    lx + 20.0
                ),
            };
            let _ = writeln!(s, "{mark}<text x=\"{}\" y=\"{ly:.1}\">{}</text>", lx + 26.0, escape(&series.name));
        }
        s.push_str("</svg>\n");
        s
    }
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
