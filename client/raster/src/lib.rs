//! # repose-raster
//!
//! SVG → PNG for the pictures of repose (storyboards, graph figures), shared by
//! the server's exports and the `repose` CLI, which rasterises what a server drew.
//! Text is set in DejaVu Sans, bundled with the project (`assets/fonts/`, its
//! licence beside it) and the only font loaded: a machine without system fonts
//! (a container, CI) draws the same labels as a desktop, and the PNGs do not
//! change with what happens to be installed.

use resvg::{tiny_skia, usvg};

/// DejaVu Sans (Bitstream Vera licence with public-domain DejaVu changes:
/// `assets/fonts/LICENSE.DejaVu`).
pub const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family every `<text>` is set in, whatever it asks for.
pub const FAMILY: &str = "DejaVu Sans";

/// Why an SVG could not be rasterised.
#[derive(Debug, thiserror::Error)]
#[error("rasterising: {0}")]
pub struct RasterError(String);

/// The options: the bundled font as the default, sans-serif and serif family.
fn options() -> usvg::Options<'static> {
    let mut options = usvg::Options { font_family: FAMILY.into(), ..usvg::Options::default() };
    let fonts = options.fontdb_mut();
    fonts.load_font_data(FONT.to_vec());
    fonts.set_sans_serif_family(FAMILY);
    fonts.set_serif_family(FAMILY);
    options
}

/// The SVG rasterised to PNG bytes at its own size.
pub fn to_png(svg: &str) -> Result<Vec<u8>, RasterError> {
    let tree = usvg::Tree::from_str(svg, &options()).map_err(|e| RasterError(e.to_string()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| RasterError("empty picture".into()))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| RasterError(e.to_string()))
}

#[cfg(test)]
mod tests {
    /// A label is drawn: its box has dark pixels, and the same picture without
    /// the text has none there.
    #[test]
    fn text_is_drawn_with_the_bundled_font() {
        let with = r##"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="40"><rect width="200" height="40" fill="#fff"/><text x="10" y="28" font-family="sans-serif" font-size="20" fill="#000">repose 0.1</text></svg>"##;
        let without = with.replace("repose 0.1", "");
        let dark = |svg: &str| {
            let png = super::to_png(svg).unwrap();
            let p = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
            p.pixels().iter().filter(|c| c.red() < 128).count()
        };
        assert_eq!(dark(&without), 0);
        assert!(dark(with) > 150, "{} dark pixels", dark(with));
    }
}
