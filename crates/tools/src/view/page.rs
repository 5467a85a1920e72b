//! The page: `assets/viewer/viewer.html` with `viewer.css`, `viewer.js` and the scene's
//! data (base64 of the deflated blob of [`super::encode`]) inlined, so that the one file
//! opens from disk with nothing else.

use std::path::Path;

use super::encode;
use super::scene::Scene;
use super::{Result, ViewError};

const HTML: &str = include_str!("../../../../assets/viewer/viewer.html");
const CSS: &str = include_str!("../../../../assets/viewer/viewer.css");
const JS: &str = include_str!("../../../../assets/viewer/viewer.js");

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PageStats {
    /// Drones.
    pub drones: usize,
    /// Frames.
    pub frames: usize,
    /// Frames per second.
    pub fps: f64,
    /// The blob before compression, bytes.
    pub raw_bytes: usize,
    /// The blob deflated, bytes.
    pub compressed_bytes: usize,
    /// The page, bytes.
    pub page_bytes: usize,
    /// Largest error of a decoded coordinate, m (half the largest quantisation step).
    pub max_error_m: f64,
}

/// The page of a scene and what it holds.
pub fn render(scene: &Scene) -> Result<(String, PageStats)> {
    let (blob, q) = encode::blob(scene)?;
    let packed = encode::deflate(&blob)?;
    let data = encode::base64(&packed);
    // The placeholders are whole lines of the template; the inlined texts cannot close
    // their element (the JS and CSS are ours; base64 has no '<').
    let html = HTML
        .replacen("/*@CSS@*/", CSS, 1)
        .replacen("/*@JS@*/", &JS.replace("</script", "<\\/script"), 1)
        .replacen("@DATA@", &data, 1);
    let stats = PageStats {
        drones: scene.drones(),
        frames: scene.times.len(),
        fps: scene.fps,
        raw_bytes: blob.len(),
        compressed_bytes: packed.len(),
        page_bytes: html.len(),
        max_error_m: q.max_error_m(),
    };
    Ok((html, stats))
}

/// Write the page of `scene` to `out` (created with its directory; written to
/// `<out>.partial` and renamed, so a page at `out` is always complete).
pub fn write(scene: &Scene, out: &Path) -> Result<PageStats> {
    let (html, stats) = render(scene)?;
    let fail = |path: &Path, e: std::io::Error| ViewError::Write {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e))?;
    }
    swarmshow_runtime::files::write_atomic(out, html.as_bytes()).map_err(|(p, e)| fail(&p, e))?;
    Ok(stats)
}

/// The embedded blob of a page written by [`write()`], inflated (for tests and tools).
pub fn blob_of_page(html: &str) -> Result<Vec<u8>> {
    let start = html
        .find("id=\"swarm-data\"")
        .and_then(|i| html[i..].find('>').map(|j| i + j + 1))
        .ok_or_else(|| ViewError::Decode("no swarm-data element in the page".into()))?;
    let end = html[start..]
        .find('<')
        .map(|j| start + j)
        .ok_or_else(|| ViewError::Decode("swarm-data is not closed".into()))?;
    encode::inflate(&encode::unbase64(&html[start..end])?)
}
