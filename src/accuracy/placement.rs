//! Where `pareto.png`'s point labels go: marks that sit on top of each other
//! share one label, and each label takes the first free spot around its
//! mark, or, where none is, the nearest free spot further out with a leader
//! line back to the mark.
//!
//! Why: the sweep's local configurations crowd into a band a few dozen
//! pixels high (their errors differ in the third decimal, and the ones of
//! one frame-cost class share their frame time), and a label that merely
//! moved down a line when it hit another, as the plot did, stacked them into
//! an unreadable band. Pixel boxes are all this needs to know; it is pure
//! so a test can check that no two labels overlap.

/// A pixel rectangle: top-left corner, width and height.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: i32,
    pub y: i32,
    pub w: i32,
    pub h: i32,
}

impl Rect {
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }

    pub fn inside(&self, o: &Rect) -> bool {
        self.x >= o.x && self.y >= o.y && self.x + self.w <= o.x + o.w && self.y + self.h <= o.y + o.h
    }

    /// The point of the rectangle nearest to `p`.
    pub fn nearest(&self, p: (i32, i32)) -> (i32, i32) {
        (p.0.clamp(self.x, self.x + self.w - 1), p.1.clamp(self.y, self.y + self.h - 1))
    }

    fn grown(&self, by: i32) -> Rect {
        Rect { x: self.x - by, y: self.y - by, w: self.w + 2 * by, h: self.h + 2 * by }
    }
}

/// A placed label: its box, and the leader line (mark to box) where it had to move away.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placed {
    pub rect: Rect,
    pub leader: Option<((i32, i32), (i32, i32))>,
}

/// Groups of points (indices) within `dx` horizontally and `dy` vertically
/// of another point of the group (single linkage), in order of first member.
pub fn cluster(points: &[(i32, i32)], dx: i32, dy: i32) -> Vec<Vec<usize>> {
    let mut group: Vec<usize> = (0..points.len()).collect();
    fn root(g: &mut [usize], mut i: usize) -> usize {
        while g[i] != i {
            g[i] = g[g[i]];
            i = g[i];
        }
        i
    }
    for i in 0..points.len() {
        for j in 0..i {
            let (a, b) = (points[i], points[j]);
            if (a.0 - b.0).abs() <= dx && (a.1 - b.1).abs() <= dy {
                let (ri, rj) = (root(&mut group, i), root(&mut group, j));
                group[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut first: Vec<Option<usize>> = vec![None; points.len()];
    for i in 0..points.len() {
        let r = root(&mut group, i);
        match first[r] {
            Some(k) => out[k].push(i),
            None => {
                first[r] = Some(out.len());
                out.push(vec![i]);
            }
        }
    }
    out
}

/// One label for several short labels ("L128 gauss", "L128 ggx16", …):
/// those with the same prefix (before the last space) are joined, the
/// repeated "ggx" dropped: "L128 gauss/ggx16/64/256".
pub fn group_label(labels: &[&str]) -> String {
    let mut by_prefix: Vec<(&str, Vec<&str>)> = Vec::new();
    for l in labels {
        let (prefix, filter) = l.rsplit_once(' ').unwrap_or((l, ""));
        match by_prefix.iter_mut().find(|(p, _)| *p == prefix) {
            Some((_, f)) => f.push(filter),
            None => by_prefix.push((prefix, vec![filter])),
        }
    }
    let parts: Vec<String> = by_prefix
        .iter()
        .map(|(prefix, filters)| {
            let mut seen_ggx = false;
            let joined: Vec<&str> = filters
                .iter()
                .map(|f| {
                    let short = if seen_ggx { f.strip_prefix("ggx").unwrap_or(f) } else { f };
                    seen_ggx |= f.starts_with("ggx");
                    short
                })
                .collect();
            if joined.iter().all(|f| f.is_empty()) { prefix.to_string() } else { format!("{prefix} {}", joined.join("/")) }
        })
        .collect();
    parts.join(", ")
}

/// A spot for a `size` label of the mark `mark` (its box), inside `bounds`,
/// clear by a pixel of every box in `taken`: first the eight spots around the
/// mark, then rings further out (a leader line then joins it to the mark).
/// None when no spot within `reach` pixels is free.
pub fn place(mark: Rect, size: (i32, i32), bounds: &Rect, taken: &[Rect], reach: i32) -> Option<Placed> {
    let (w, h) = size;
    let free = |r: &Rect| r.inside(bounds) && !taken.iter().any(|t| t.grown(1).overlaps(r));
    let (cx, cy) = (mark.x + mark.w / 2, mark.y + mark.h / 2);
    let (right, left) = (mark.x + mark.w + 3, mark.x - 3 - w);
    let (above, below, mid) = (mark.y - 1 - h, mark.y + mark.h + 1, cy - h / 2);
    let near =
        [(right, mid), (left, mid), (right, above), (right, below), (left, above), (left, below), (cx - w / 2, above), (cx - w / 2, below)];
    if let Some(&(x, y)) = near.iter().find(|&&(x, y)| free(&Rect { x, y, w, h })) {
        return Some(Placed { rect: Rect { x, y, w, h }, leader: None });
    }
    // Rings of 24 directions, a line height apart: the nearest free spot, its centre that far from the mark.
    for ring in 1..=(reach / h.max(1)) {
        let d = f64::from(mark.w.max(mark.h) + ring * h);
        for k in 0..24 {
            let a = std::f64::consts::TAU * f64::from(k) / 24.0;
            // Wide labels sit further out sideways: the ring is an ellipse in the label's proportions.
            let sx = (f64::from(w) / f64::from(h.max(1))).max(1.0).sqrt();
            let (x, y) = (cx + (d * sx * a.cos()) as i32 - w / 2, cy + (d * a.sin()) as i32 - h / 2);
            let r = Rect { x, y, w, h };
            if free(&r) {
                return Some(Placed { rect: r, leader: Some(((cx, cy), r.nearest((cx, cy)))) });
            }
        }
    }
    None
}
