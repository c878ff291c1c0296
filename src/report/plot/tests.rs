use super::draw::*;
use super::text::*;
use super::*;

#[test]
fn ticks_are_nice_and_cover_the_range() {
    let (t, step) = ticks(0.0, 60.0, 6);
    assert_eq!(step, 10.0);
    assert_eq!(t.first().map(|x| x.1.as_str()), Some("0"));
    assert_eq!(t.last().map(|x| x.1.as_str()), Some("60"));
    let (t, step) = ticks(-0.013, 0.027, 4);
    assert!((step - 0.01).abs() < 1e-15);
    assert!(t.iter().any(|x| x.1 == "0.00"));
    assert!(t.iter().any(|x| x.1 == "−0.01"));
    // A short axis still gets at least three ticks.
    assert!(ticks(-47.0, 47.0, 2).0.len() >= 3);
    for (v, _) in &t {
        assert!(*v >= -0.013 - 1e-12 && *v <= 0.027 + 1e-12);
    }
}

#[test]
fn flags_merge_into_spans() {
    let x: Vec<f64> = (0..10).map(|i| i as f64 * 0.5).collect();
    let f = [
        false, true, true, false, false, true, false, false, true, true,
    ];
    let s = VSpans::from_flags("sat", &x, &f, Color::BLUE, 0.3);
    assert_eq!(s.spans, vec![(0.5, 1.5), (2.5, 3.0), (4.0, 5.0)]);
}

#[test]
fn markup_splits_sub_and_superscripts() {
    let m = markup("τ_{F,1} x^{2}");
    assert_eq!(
        m,
        vec![
            ("τ".to_string(), None),
            ("F,1".to_string(), Some(true)),
            (" x".to_string(), None),
            ("2".to_string(), Some(false)),
        ]
    );
}

#[test]
fn decimation_keeps_the_envelope() {
    // A dense square wave: the decimated path must still reach both levels
    // and be much shorter than the raw one.
    let n = 20_000;
    let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let y: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { -1.0 } else { 1.0 })
        .collect();
    let p = Panel::new("t", "y")
        .y_range(-2.0, 2.0)
        .line(Line::new("sq", x, y, Color::BLUE));
    let svg = Figure::new(600.0, 300.0, 1, 1).panel(p).to_svg();
    assert!(svg.len() < 200_000, "svg is {} bytes", svg.len());
    // Both extreme pixel rows appear in the path.
    let m = Map {
        px0: 62.0,
        px1: 586.0,
        py0: 14.0, // figure top 4 + panel top 10
        py1: 256.0,
        x0: 0.0,
        x1: 1.0,
        y0: -2.0,
        y1: 2.0,
    };
    let (top, bot) = (fmt(m.y(1.0)), fmt(m.y(-1.0)));
    assert!(svg.contains(&format!(" {top}")) && svg.contains(&format!(" {bot}")));
}

#[test]
fn non_finite_samples_break_the_line() {
    let l = Line::new(
        "",
        vec![0.0, 1.0, 2.0, 3.0],
        vec![0.0, 1.0, f64::NAN, 1.0],
        Color::RED,
    );
    let m = Map {
        px0: 0.0,
        px1: 100.0,
        py0: 0.0,
        py1: 100.0,
        x0: 0.0,
        x1: 3.0,
        y0: 0.0,
        y1: 1.0,
    };
    let d = line_path(&l, &m);
    assert_eq!(d.matches('M').count(), 2, "{d}");
    assert!(!d.contains("NaN"));
}

#[test]
fn a_huge_circle_becomes_its_visible_arc_on_the_circle() {
    // The unit circle seen through a small window near z = 1.
    let m = Map {
        px0: 0.0,
        px1: 500.0,
        py0: 0.0,
        py1: 500.0,
        x0: 0.95,
        x1: 1.01,
        y0: -0.03,
        y1: 0.03,
    };
    let c = Circle::new("", 0.0, 0.0, 1.0, Color::BLACK);
    let d = arc_path(&c, &m);
    assert!(!d.is_empty());
    let nums: Vec<f64> = d
        .split(['M', 'L', ' '])
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect();
    assert!(nums.len() >= 10, "{} coordinates", nums.len());
    for p in nums.chunks(2) {
        // Back to data coordinates: on the unit circle to within a pixel.
        let x = m.x0 + p[0] / 500.0 * (m.x1 - m.x0);
        let y = m.y0 + (500.0 - p[1]) / 500.0 * (m.y1 - m.y0);
        assert!(
            ((x * x + y * y).sqrt() - 1.0).abs() < 2.0 * (m.x1 - m.x0) / 500.0,
            "({x}, {y})"
        );
        assert!(y.abs() <= 0.03 * 1.1 + 1e-9);
    }
    // And the SVG uses a path, not a 10 000-px ellipse.
    let svg = Figure::new(600.0, 600.0, 1, 1)
        .panel(
            Panel::new("Re", "Im")
                .x_range(0.95, 1.01)
                .y_range(-0.03, 0.03)
                .circle(c),
        )
        .to_svg();
    assert!(!svg.contains("<ellipse"), "huge circle drawn as an ellipse");
}
