//! A [`Drawing`] as an SVG 1.1 document: shapes in order, the clipped ones in groups that
//! clip to the axes, text as `<text>` in the bundled font's family (selectable and editable
//! in a vector editor), map cells with `shape-rendering="crispEdges"`.

use std::fmt::Write;

use super::draw::{Anchor, Drawing, Item, Pen, Px, Shape, finite};
use super::font::FAMILY;
use super::palette::hex;

/// `x` with at most two decimals, no trailing zeros.
fn num(x: f32) -> String {
    let s = format!("{:.2}", if x.abs() < 0.005 { 0.0 } else { x });
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn points(p: &[Px]) -> String {
    let mut s = String::with_capacity(p.len() * 12);
    for (k, q) in p.iter().enumerate() {
        let _ = write!(s, "{}{},{}", if k == 0 { "" } else { " " }, num(q[0]), num(q[1]));
    }
    s
}

/// The paint attributes of an item.
fn paint(item: &Item) -> String {
    let mut s = format!(" class=\"{}\"", item.class);
    match item.fill {
        Some((c, o)) => {
            let _ = write!(s, " fill=\"{}\"", hex(c));
            if o < 1.0 {
                let _ = write!(s, " fill-opacity=\"{}\"", num(o));
            }
        }
        None => s.push_str(" fill=\"none\""),
    }
    if let Some(Pen { colour, width, opacity, dash }) = item.pen {
        let _ = write!(s, " stroke=\"{}\" stroke-width=\"{}\"", hex(colour), num(width));
        if opacity < 1.0 {
            let _ = write!(s, " stroke-opacity=\"{}\"", num(opacity));
        }
        if let Some([on, off]) = dash {
            let _ = write!(s, " stroke-dasharray=\"{},{}\"", num(on), num(off));
        }
        if !matches!(item.shape, Shape::Rect(_) | Shape::Circle(..)) {
            s.push_str(" stroke-linecap=\"round\" stroke-linejoin=\"round\"");
        }
    }
    if item.crisp {
        s.push_str(" shape-rendering=\"crispEdges\"");
    }
    s
}

/// Writes `item`; points that are not finite (a diverged run) are left out, as the
/// rasteriser leaves them.
fn element(out: &mut String, item: &Item) {
    let p = paint(item);
    let _ = match &item.shape {
        Shape::Circle(c, r) if !(finite(c) && r.is_finite()) => Ok(()),
        Shape::Rect([x, y, w, h]) => {
            writeln!(out, "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"{p}/>", num(*x), num(*y), num(*w), num(*h))
        }
        Shape::Circle(c, r) => {
            writeln!(out, "<circle cx=\"{}\" cy=\"{}\" r=\"{}\"{p}/>", num(c[0]), num(c[1]), num(*r))
        }
        Shape::Polyline(pts) => {
            let pts: Vec<Px> = pts.iter().copied().filter(finite).collect();
            writeln!(out, "<polyline points=\"{}\"{p}/>", points(&pts))
        }
        Shape::Segments(segs) => {
            let mut d = String::with_capacity(segs.len() * 24);
            for [a, b] in segs.iter().filter(|[a, b]| finite(a) && finite(b)) {
                let _ = write!(d, "M{} {}L{} {}", num(a[0]), num(a[1]), num(b[0]), num(b[1]));
            }
            writeln!(out, "<path d=\"{d}\"{p}/>")
        }
        Shape::Text { at, text, size, anchor, turned } => {
            let anchor = match anchor {
                Anchor::Start => "start",
                Anchor::Middle => "middle",
                Anchor::End => "end",
            };
            let (x, y) = (num(at[0]), num(at[1]));
            let turn = if *turned { format!(" transform=\"rotate(-90 {x} {y})\"") } else { String::new() };
            writeln!(
                out,
                "<text x=\"{x}\" y=\"{y}\" font-family=\"{FAMILY}\" font-size=\"{}\" text-anchor=\"{anchor}\"{turn}{p}>{}</text>",
                num(*size),
                escape(text)
            )
        }
    };
}

/// The SVG document of `items` drawn over `drawing`'s own.
pub(crate) fn write(drawing: &Drawing, more: &[Item]) -> String {
    let (w, h) = (drawing.width, drawing.height);
    let [ax, ay, aw, ah] = drawing.axes;
    let mut out = String::new();
    let _ = writeln!(out, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">"
    );
    let _ = writeln!(
        out,
        "<defs><clipPath id=\"axes\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath></defs>",
        num(ax),
        num(ay),
        num(aw),
        num(ah)
    );
    let mut clipped = false;
    for item in drawing.items.iter().chain(more) {
        if item.clip != clipped {
            out.push_str(if item.clip { "<g clip-path=\"url(#axes)\">\n" } else { "</g>\n" });
            clipped = item.clip;
        }
        element(&mut out, item);
    }
    if clipped {
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::draw::Pen;

    #[test]
    fn shapes_become_elements_and_text_is_escaped() {
        let d = Drawing {
            width: 100,
            height: 50,
            axes: [10.0, 5.0, 80.0, 40.0],
            items: vec![Item::filled(Shape::Rect([0.0, 0.0, 100.0, 50.0]), [255, 255, 255], "panel")],
        };
        let more = [
            Item::stroked(Shape::Circle([20.0, 20.0], 3.0), Pen::solid([1, 2, 3], 1.0), "robot").clipped(),
            Item::text([50.0, 45.0], "a < b & ξ", 10.0, Anchor::Middle, "title"),
        ];
        let svg = write(&d, &more);
        assert!(svg.contains("<circle cx=\"20\" cy=\"20\" r=\"3\" class=\"robot\" fill=\"none\" stroke=\"#010203\""));
        assert!(svg.contains(">a &lt; b &amp; ξ</text>"));
        assert_eq!(svg.matches("<g clip-path").count(), 1);
        assert_eq!(svg.matches("</g>").count(), 1);
        // A diverged robot (NaN) is left out, not written as "NaN".
        let lost = [
            Item::filled(Shape::Circle([f32::NAN, 1.0], 3.0), [0, 0, 0], "follower"),
            Item::stroked(
                Shape::Segments(vec![[[0.0, 0.0], [f32::INFINITY, 1.0]]]),
                Pen::solid([0, 0, 0], 1.0),
                "link",
            ),
        ];
        let svg = write(&d, &lost);
        assert!(!svg.contains("NaN") && !svg.contains("inf") && !svg.contains("<circle"), "{svg}");
        assert_eq!(num(0.004), "0");
        assert_eq!(num(-2.5), "-2.5");
    }
}
