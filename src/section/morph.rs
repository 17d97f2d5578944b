//! Morphological enhancement (the method's step 5): opening then closing with a disk, keeping
//! the stalk component (the largest one that reaches the crop's bottom edge), filling holes.

use crate::error::{Error, Result};
use image::GrayImage;
use serde::{Deserialize, Serialize};

/// Parameters of the morphology stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MorphParams {
    /// Radius of the disk for opening and closing, px (default 3; 0 skips both).
    pub radius_px: u8,
    /// Fill holes inside the stalk component (default true).
    pub fill_holes: bool,
}

impl Default for MorphParams {
    fn default() -> Self {
        MorphParams {
            radius_px: 3,
            fill_holes: true,
        }
    }
}

/// Half-widths of the disk's rows: `hw[dy] = ⌊√(r² − dy²)⌋`, so a pixel offset (dx, dy) is in the
/// disk exactly when its Euclidean distance is ≤ r.
fn disk_half_widths(r: u8) -> Vec<usize> {
    let r2 = (r as usize) * (r as usize);
    (0..=r as usize)
        .map(|dy| ((r2 - dy * dy) as f64).sqrt().floor() as usize)
        .collect()
}

/// For each pixel of the class, how many pixels the class extends beyond it on *both* sides
/// of the row (`min(left, right)`), the image border counting as the class forever; pixels not
/// in the class get −1.
fn row_reach(row: &[u8], fg: bool, out: &mut [i32]) {
    let w = row.len();
    let is = |v: u8| (v != 0) == fg;
    // Left extents (border = infinite).
    let mut run: i32 = i32::MAX / 2;
    for x in 0..w {
        if is(row[x]) {
            out[x] = run;
            run = run.saturating_add(1);
        } else {
            out[x] = -1;
            run = 0;
        }
    }
    run = i32::MAX / 2;
    for x in (0..w).rev() {
        if is(row[x]) {
            out[x] = out[x].min(run);
            run = run.saturating_add(1);
        } else {
            run = 0;
        }
    }
}

/// Binary erosion of the `fg` class with a disk of radius `r`: a pixel stays in the class when
/// every pixel of the disk around it that lies inside the image is in the class (outside the
/// image does not erode — the convention of imageproc's `erode`/`dilate`).
fn erode_class(mask: &GrayImage, r: u8, fg: bool) -> GrayImage {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let hw = disk_half_widths(r);
    let raw = mask.as_raw();
    let mut reach = vec![0i32; w * h];
    for y in 0..h {
        row_reach(&raw[y * w..(y + 1) * w], fg, &mut reach[y * w..(y + 1) * w]);
    }
    let (on, off) = if fg { (255u8, 0u8) } else { (0u8, 255u8) };
    let mut out = vec![0u8; w * h];
    let ri = r as isize;
    let mut keep = vec![0u8; w];
    for y in 0..h {
        keep.iter_mut().for_each(|k| *k = 1);
        // One contiguous pass per disk row: vectorises.
        for dy in -ri..=ri {
            let yy = y as isize + dy;
            if yy < 0 || yy >= h as isize {
                continue;
            }
            let need = hw[dy.unsigned_abs()] as i32;
            let rr = &reach[yy as usize * w..(yy as usize + 1) * w];
            for (k, v) in keep.iter_mut().zip(rr) {
                *k &= (*v >= need) as u8;
            }
        }
        for (o, k) in out[y * w..(y + 1) * w].iter_mut().zip(&keep) {
            *o = if *k != 0 { on } else { off };
        }
    }
    GrayImage::from_raw(w as u32, h as u32, out).expect("size")
}

/// Erosion with a disk of radius `r` (Euclidean distance ≤ r).
pub fn erode(mask: &GrayImage, r: u8) -> GrayImage {
    erode_class(mask, r, true)
}

/// Dilation with a disk of radius `r` (the erosion of the background).
pub fn dilate(mask: &GrayImage, r: u8) -> GrayImage {
    erode_class(mask, r, false)
}

/// Opening then closing with a disk of radius `r` (Euclidean distance ≤ r). Computed with
/// per-row run lengths (O(r) per pixel); identical to imageproc's `open`/`close` with
/// `Norm::L2` (checked in the tests), several times faster.
pub fn open_close(mask: &GrayImage, r: u8) -> GrayImage {
    if r == 0 {
        return mask.clone();
    }
    let opened = dilate(&erode(mask, r), r);
    erode(&dilate(&opened, r), r)
}

/// Runs of one class per row: (row, start, end) half-open, in row-major order, plus the index
/// of each row's first run.
fn runs(raw: &[u8], w: usize, h: usize, fg: bool) -> (Vec<(usize, usize, usize)>, Vec<usize>) {
    let mut out = Vec::new();
    let mut first = Vec::with_capacity(h + 1);
    for y in 0..h {
        first.push(out.len());
        let row = &raw[y * w..(y + 1) * w];
        let mut x = 0;
        while x < w {
            if (row[x] != 0) == fg {
                let a = x;
                while x < w && (row[x] != 0) == fg {
                    x += 1;
                }
                out.push((y, a, x));
            } else {
                x += 1;
            }
        }
    }
    first.push(out.len());
    (out, first)
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Labels the runs by connectivity (8-connected when `diag`, else 4-connected): returns each
/// run's root.
fn label_runs(runs: &[(usize, usize, usize)], first: &[usize], diag: bool) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    let slack = diag as usize;
    for y in 1..first.len() - 1 {
        let (mut i, ie) = (first[y - 1], first[y]);
        let (mut j, je) = (first[y], first[y + 1]);
        // Merge-walk the two rows' runs; runs overlap (with diagonal slack) → same component.
        while i < ie && j < je {
            let (_, a1, b1) = runs[i];
            let (_, a2, b2) = runs[j];
            if a1 < b2 + slack && a2 < b1 + slack {
                let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                if ri != rj {
                    parent[ri.max(rj)] = ri.min(rj);
                }
            }
            if b1 < b2 {
                i += 1;
            } else {
                j += 1;
            }
        }
    }
    (0..runs.len()).map(|i| find(&mut parent, i)).collect()
}

/// Keeps the largest 8-connected foreground component touching the bottom row (the first,
/// from the left, among equals). Run-length labelling: O(runs), not O(pixels).
///
/// Errors when no foreground component reaches the bottom row (no stalk in the crop).
pub fn keep_stalk(mask: &GrayImage) -> Result<GrayImage> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let (rs, first) = runs(mask.as_raw(), w, h, true);
    let root = label_runs(&rs, &first, true);
    let mut area = vec![0usize; rs.len()];
    for (k, (_, a, b)) in rs.iter().enumerate() {
        area[root[k]] += b - a;
    }
    let mut best: Option<usize> = None;
    for &r in &root[first[h - 1]..first[h]] {
        if best.is_none_or(|b| area[r] > area[b]) {
            best = Some(r);
        }
    }
    let Some(best) = best else {
        return Err(Error::Section(
            "no stalk: no foreground region reaches the bottom of the crop".into(),
        ));
    };
    let mut out = vec![0u8; w * h];
    for (k, (y, a, b)) in rs.iter().enumerate() {
        if root[k] == best {
            out[y * w + a..y * w + b].fill(255);
        }
    }
    Ok(GrayImage::from_raw(w as u32, h as u32, out).expect("size"))
}

/// The bounding box `(x0, y0, x1, y1)` (inclusive) of every 8-connected foreground component
/// of `mask`, in the raster order of each component's first pixel. Run-length labelling, as
/// `keep_stalk`.
pub fn component_boxes(mask: &GrayImage) -> Vec<(u32, u32, u32, u32)> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let (rs, first) = runs(mask.as_raw(), w, h, true);
    let root = label_runs(&rs, &first, true);
    let mut slot = vec![usize::MAX; rs.len()];
    let mut boxes: Vec<(u32, u32, u32, u32)> = Vec::new();
    for (k, &(y, a, b)) in rs.iter().enumerate() {
        let r = root[k];
        if slot[r] == usize::MAX {
            slot[r] = boxes.len();
            boxes.push((u32::MAX, u32::MAX, 0, 0));
        }
        let bx = &mut boxes[slot[r]];
        bx.0 = bx.0.min(a as u32);
        bx.1 = bx.1.min(y as u32);
        bx.2 = bx.2.max(b as u32 - 1);
        bx.3 = bx.3.max(y as u32);
    }
    boxes
}

/// Fills holes: background regions (4-connected) that do not touch the image border.
pub fn fill_holes(mask: &GrayImage) -> GrayImage {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let (rs, first) = runs(mask.as_raw(), w, h, false);
    let root = label_runs(&rs, &first, false);
    let mut border = vec![false; rs.len()];
    for (k, (y, a, b)) in rs.iter().enumerate() {
        if *y == 0 || *y == h - 1 || *a == 0 || *b == w {
            border[root[k]] = true;
        }
    }
    let mut out = mask.as_raw().clone();
    for (k, (y, a, b)) in rs.iter().enumerate() {
        if !border[root[k]] {
            out[y * w + a..y * w + b].fill(255);
        }
    }
    GrayImage::from_raw(w as u32, h as u32, out).expect("size")
}

/// The whole stage: open/close, keep the stalk, fill holes.
pub fn enhance(mask: &GrayImage, p: &MorphParams) -> Result<GrayImage> {
    let m = open_close(mask, p.radius_px);
    let m = keep_stalk(&m)?;
    Ok(if p.fill_holes { fill_holes(&m) } else { m })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// The boxes agree with imageproc's 8-connected labelling (the reference) on a pseudo-random
    /// mask, and by hand on a small one: two diagonal-touching pixels are one component.
    #[test]
    fn component_boxes_match_imageproc_labelling() {
        let m = img(&["#..##", ".#..#", ".....", "##..#"]);
        let mut b = component_boxes(&m);
        b.sort();
        assert_eq!(
            b,
            vec![(0, 0, 1, 1), (0, 3, 1, 3), (3, 0, 4, 1), (4, 3, 4, 3)]
        );
        let mut state = 12345u64;
        let big = GrayImage::from_fn(97, 61, |_, _| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            Luma([if (state >> 33) % 5 < 2 { 255 } else { 0 }])
        });
        let lab = imageproc::region_labelling::connected_components(
            &big,
            imageproc::region_labelling::Connectivity::Eight,
            Luma([0u8]),
        );
        let n = lab.as_raw().iter().copied().max().unwrap() as usize;
        let mut want = vec![(u32::MAX, u32::MAX, 0u32, 0u32); n + 1];
        for (x, y, l) in lab.enumerate_pixels() {
            let w = &mut want[l.0[0] as usize];
            if l.0[0] != 0 {
                *w = (w.0.min(x), w.1.min(y), w.2.max(x), w.3.max(y));
            }
        }
        let mut want: Vec<_> = want.into_iter().skip(1).collect();
        want.sort();
        let mut got = component_boxes(&big);
        got.sort();
        assert!(n > 50, "the mask has many components ({n})");
        assert_eq!(got, want);
    }

    fn img(rows: &[&str]) -> GrayImage {
        let h = rows.len() as u32;
        let w = rows[0].len() as u32;
        GrayImage::from_fn(w, h, |x, y| {
            Luma([if rows[y as usize].as_bytes()[x as usize] == b'#' {
                255
            } else {
                0
            }])
        })
    }

    #[test]
    fn keeps_the_component_on_the_bottom_and_fills_its_hole() {
        let m = img(&[
            "##.......", // a fragment in the corner (does not reach the bottom)
            "##.......", //
            ".........", //
            "..#####..", //
            "..#...#..", // hole
            "..#####..", //
            "..#####..", //
        ]);
        let k = keep_stalk(&m).unwrap();
        assert_eq!(k.get_pixel(0, 0).0[0], 0, "fragment dropped");
        assert_eq!(k.get_pixel(2, 6).0[0], 255);
        let f = fill_holes(&k);
        assert_eq!(f.get_pixel(4, 4).0[0], 255, "hole filled");
        assert_eq!(f.get_pixel(0, 4).0[0], 0, "outside stays background");
    }

    #[test]
    fn opening_removes_specks_smaller_than_the_disk() {
        let mut m = GrayImage::from_fn(30, 30, |_, y| Luma([if y >= 15 { 255 } else { 0 }]));
        m.put_pixel(5, 5, Luma([255])); // a speck
        let o = open_close(&m, 2);
        assert_eq!(o.get_pixel(5, 5).0[0], 0);
        assert_eq!(o.get_pixel(15, 20).0[0], 255);
        assert_eq!(o.get_pixel(15, 15).0[0], 255, "a straight edge is kept");
        assert_eq!(o.get_pixel(15, 14).0[0], 0);
    }

    #[test]
    fn disk_morphology_matches_imageproc_l2() {
        use imageproc::distance_transform::Norm;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for r in 1..=4u8 {
            for density in [0.3, 0.6, 0.85] {
                let m = GrayImage::from_fn(37, 29, |_, _| {
                    Luma([if rng.gen::<f64>() < density { 255 } else { 0 }])
                });
                assert_eq!(
                    erode(&m, r),
                    imageproc::morphology::erode(&m, Norm::L2, r),
                    "erode r={r}"
                );
                assert_eq!(
                    dilate(&m, r),
                    imageproc::morphology::dilate(&m, Norm::L2, r),
                    "dilate r={r}"
                );
                let want = imageproc::morphology::close(
                    &imageproc::morphology::open(&m, Norm::L2, r),
                    Norm::L2,
                    r,
                );
                assert_eq!(open_close(&m, r), want, "open_close r={r}");
            }
        }
    }

    #[test]
    fn components_match_imageproc_labelling() {
        use imageproc::region_labelling::{connected_components, Connectivity};
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for _ in 0..20 {
            let m = GrayImage::from_fn(41, 23, |_, _| {
                Luma([if rng.gen::<f64>() < 0.55 { 255 } else { 0 }])
            });
            // Reference: label with imageproc, take the largest component on the bottom row.
            let l = connected_components(&m, Connectivity::Eight, Luma([0u8]));
            let mut area = std::collections::HashMap::new();
            for p in l.pixels() {
                *area.entry(p.0[0]).or_insert(0usize) += 1;
            }
            let mut best = 0;
            for x in 0..41 {
                let id = l.get_pixel(x, 22).0[0];
                if id != 0 && (best == 0 || area[&id] > area[&best]) {
                    best = id;
                }
            }
            match keep_stalk(&m) {
                Ok(k) => {
                    for (a, b) in k.pixels().zip(l.pixels()) {
                        assert_eq!(a.0[0] == 255, b.0[0] == best && best != 0);
                    }
                }
                Err(_) => assert_eq!(best, 0),
            }
            // Holes: background 4-components not touching the border.
            let inv = GrayImage::from_fn(41, 23, |x, y| Luma([255 - m.get_pixel(x, y).0[0]]));
            let lb = connected_components(&inv, Connectivity::Four, Luma([0u8]));
            let mut border = std::collections::HashSet::new();
            for (x, y, p) in lb.enumerate_pixels() {
                if x == 0 || y == 0 || x == 40 || y == 22 {
                    border.insert(p.0[0]);
                }
            }
            let f = fill_holes(&m);
            for (x, y, p) in f.enumerate_pixels() {
                let id = lb.get_pixel(x, y).0[0];
                let want = m.get_pixel(x, y).0[0] == 255 || (id != 0 && !border.contains(&id));
                assert_eq!(p.0[0] == 255, want);
            }
        }
    }

    #[test]
    fn no_stalk_is_an_error() {
        let m = img(&["###", "...", "..."]);
        assert!(keep_stalk(&m).unwrap_err().to_string().contains("no stalk"));
    }
}
