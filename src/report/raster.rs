//! SVG → PNG with no system fonts or libraries: `resvg` (pure Rust) renders
//! the SVG, and every `<text>` is set in DejaVu Sans, whose TTF bytes ship
//! inside the `dejavu` crate (DejaVu's licence: Bitstream Vera terms, DejaVu
//! changes in the public domain). No font is looked up on the machine.

use super::ReportError;
use resvg::tiny_skia;
use resvg::usvg::{self, fontdb};
use std::sync::{Arc, LazyLock};

/// Which fonts the rasteriser may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fonts {
    /// DejaVu Sans (regular and bold) from the `dejavu` crate's bytes; every
    /// family name, generic or not, resolves to it. Nothing on the host is
    /// looked up.
    #[default]
    Embedded,
    /// No fonts at all (text is dropped). Only for tests that show the
    /// embedded font is what makes text appear.
    None,
}

static EMBEDDED: LazyLock<Arc<fontdb::Database>> = LazyLock::new(|| {
    let mut db = fontdb::Database::new();
    db.load_font_source(fontdb::Source::Binary(Arc::new(dejavu::sans::regular())));
    db.load_font_source(fontdb::Source::Binary(Arc::new(dejavu::sans::bold())));
    let fam = super::plot::FONT_FAMILY;
    db.set_serif_family(fam);
    db.set_sans_serif_family(fam);
    db.set_monospace_family(fam);
    db.set_cursive_family(fam);
    db.set_fantasy_family(fam);
    Arc::new(db)
});

/// Rasterise an SVG document to an RGBA pixmap at `scale` (1.0 = one pixel
/// per SVG user unit), on a white background.
pub fn rasterize_with(
    svg: &str,
    scale: f32,
    fonts: Fonts,
) -> Result<tiny_skia::Pixmap, ReportError> {
    let db = match fonts {
        Fonts::Embedded => EMBEDDED.clone(),
        Fonts::None => Arc::new(fontdb::Database::new()),
    };
    let opt = usvg::Options {
        font_family: super::plot::FONT_FAMILY.to_string(),
        fontdb: db,
        ..Default::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt)
        .map_err(|e| ReportError::Render(format!("the SVG does not parse: {e}")))?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let mut pix = tiny_skia::Pixmap::new(w.max(1), h.max(1))
        .ok_or_else(|| ReportError::Render(format!("cannot allocate a {w}×{h} pixmap")))?;
    pix.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pix.as_mut(),
    );
    Ok(pix)
}

/// Rasterise an SVG document to PNG bytes at `scale`, text in the embedded
/// DejaVu Sans. The pixmap is opaque (white background), so it is written
/// as 8-bit RGB with adaptive filtering and the strongest deflate level:
/// about half the bytes of an RGBA PNG at default settings.
pub fn svg_to_png(svg: &str, scale: f32) -> Result<Vec<u8>, ReportError> {
    let pix = rasterize_with(svg, scale, Fonts::Embedded)?;
    encode_rgb_png(&pix)
}

/// PNG bytes of an opaque pixmap as 8-bit RGB (alpha dropped: premultiplied
/// colour equals colour where alpha is 255, which the white fill ensures).
pub fn encode_rgb_png(pix: &tiny_skia::Pixmap) -> Result<Vec<u8>, ReportError> {
    let rgb: Vec<u8> = pix
        .pixels()
        .iter()
        .flat_map(|p| [p.red(), p.green(), p.blue()])
        .collect();
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, pix.width(), pix.height());
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let err = |e: png::EncodingError| ReportError::Render(format!("PNG encoding failed: {e}"));
        let mut w = enc.write_header().map_err(err)?;
        w.write_image_data(&rgb).map_err(err)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dark_pixels(p: &tiny_skia::Pixmap) -> usize {
        p.pixels()
            .iter()
            .filter(|c| c.red() < 128 && c.green() < 128 && c.blue() < 128)
            .count()
    }

    #[test]
    fn text_renders_with_the_embedded_font_and_only_with_it() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="40">
            <text x="10" y="28" font-family="DejaVu Sans" font-size="20">q̇₁ τ<tspan baseline-shift="sub" font-size="14">F,1</tspan></text></svg>"#;
        let with = rasterize_with(svg, 1.0, Fonts::Embedded).unwrap();
        let without = rasterize_with(svg, 1.0, Fonts::None).unwrap();
        assert_eq!(
            dark_pixels(&without),
            0,
            "no font, no ink: the oracle is meaningful"
        );
        assert!(
            dark_pixels(&with) > 100,
            "text must leave ink: {}",
            dark_pixels(&with)
        );
    }

    #[test]
    fn png_has_the_right_size_and_signature() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="30" height="20"><rect width="30" height="20" fill="red"/></svg>"#;
        let png = svg_to_png(svg, 2.0).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR width and height, big-endian, at bytes 16..24.
        let w = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
        let h = u32::from_be_bytes([png[20], png[21], png[22], png[23]]);
        assert_eq!((w, h), (60, 40));
    }

    #[test]
    fn bad_svg_is_an_error_not_a_panic() {
        assert!(svg_to_png("<svg", 1.0).is_err());
    }
}
