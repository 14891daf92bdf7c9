//! A bounding-volume hierarchy of axis-aligned boxes over fixed shapes (the
//! obstacles of a scene): built once, it finds the shapes within a distance
//! of a query box, or the nearest one, visiting a number of nodes that grows
//! with what it finds and the logarithm of the scene, not with its size.

use nalgebra::Vector3;

use super::shape::Shape;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The lowest corner (m).
    pub min: Vector3<f64>,
    /// The highest corner (m).
    pub max: Vector3<f64>,
}

impl Aabb {
    /// The smallest box that holds the shape.
    pub fn of(shape: &Shape) -> Aabb {
        match *shape {
            Shape::Sphere { center, radius } => {
                let r = Vector3::repeat(radius);
                Aabb { min: center - r, max: center + r }
            }
            Shape::Capsule { a, b, radius } => {
                let r = Vector3::repeat(radius);
                Aabb { min: a.inf(&b) - r, max: a.sup(&b) + r }
            }
            Shape::Box { pose, half_extents } => {
                // |R| h: the half extents of the rotated box along the axes.
                let reach = pose.rotation.abs() * half_extents;
                Aabb { min: pose.translation - reach, max: pose.translation + reach }
            }
        }
    }

    /// The smallest box that holds both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.inf(&other.min), max: self.max.sup(&other.max) }
    }

    /// The distance between the boxes (0 when they overlap): no point of
    /// one is nearer than this to a point of the other.
    pub fn distance(&self, other: &Aabb) -> f64 {
        let gap = (other.min - self.max).sup(&(self.min - other.max)).sup(&Vector3::zeros());
        gap.norm()
    }

    fn center(&self) -> Vector3<f64> {
        (self.min + self.max) * 0.5
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    aabb: Aabb,
    /// Leaf: the range of `order` it holds; inner: its children (first, second).
    first: usize,
    count: usize,
    leaf: bool,
}

/// Shapes per leaf.
const LEAF: usize = 4;
/// The traversal's stack: enough for a tree of 2⁴⁸ leaves built by median
/// splits (depth ⌈log₂(n / LEAF)⌉ + 1).
const DEPTH: usize = 64;

/// The hierarchy over a fixed list of shapes, indexed as given.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<usize>,
    boxes: Vec<Aabb>,
}

impl Bvh {
    /// Builds the tree over `shapes` by median splits along the longest axis
    /// of their centres.
    pub fn new(shapes: &[Shape]) -> Bvh {
        let boxes: Vec<Aabb> = shapes.iter().map(Aabb::of).collect();
        let mut bvh = Bvh { nodes: Vec::new(), order: (0..boxes.len()).collect(), boxes };
        if !bvh.boxes.is_empty() {
            bvh.build(0, bvh.boxes.len());
        }
        bvh
    }

    /// The number of shapes.
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    /// Does it hold no shapes?
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    /// Builds the node of `order[start..start + count]`; returns its index.
    fn build(&mut self, start: usize, count: usize) -> usize {
        let items = &mut self.order[start..start + count];
        let aabb = items.iter().map(|&i| self.boxes[i]).reduce(|a, b| a.union(&b)).expect("a node holds shapes");
        let index = self.nodes.len();
        self.nodes.push(Node { aabb, first: start, count, leaf: true });
        if count <= LEAF {
            return index;
        }
        let extent = aabb.max - aabb.min;
        let axis = extent.imax();
        let half = count / 2;
        let boxes = &self.boxes;
        items.select_nth_unstable_by(half, |&a, &b| boxes[a].center()[axis].total_cmp(&boxes[b].center()[axis]));
        let first = self.build(start, half);
        let second = self.build(start + half, count - half);
        self.nodes[index] = Node { aabb, first, count: second, leaf: false };
        index
    }

    /// Calls `found(i)` for every shape whose box is within `reach` of
    /// `query` (every shape within `reach` of anything inside `query`, and
    /// perhaps a few more).
    pub fn within(&self, query: &Aabb, reach: f64, mut found: impl FnMut(usize)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = [0usize; DEPTH];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = self.nodes[stack[top]];
            if node.aabb.distance(query) > reach {
                continue;
            }
            if node.leaf {
                for &i in &self.order[node.first..node.first + node.count] {
                    if self.boxes[i].distance(query) <= reach {
                        found(i);
                    }
                }
            } else {
                stack[top] = node.first;
                stack[top + 1] = node.count;
                top += 2;
            }
        }
    }

    /// The least `exact(i)` over the shapes nearer than `best` by their
    /// boxes, and `best` if none is nearer: a branch and bound on the boxes'
    /// distances to `query`, which bound `exact` from below.
    pub fn nearest(&self, query: &Aabb, mut best: f64, mut exact: impl FnMut(usize) -> f64) -> f64 {
        if self.nodes.is_empty() {
            return best;
        }
        let mut stack = [0usize; DEPTH];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = self.nodes[stack[top]];
            if node.aabb.distance(query) >= best {
                continue;
            }
            if node.leaf {
                for &i in &self.order[node.first..node.first + node.count] {
                    if self.boxes[i].distance(query) < best {
                        best = best.min(exact(i));
                    }
                }
            } else {
                // The nearer child last, so it is searched first.
                let (a, b) = (node.first, node.count);
                let (near, far) = if self.nodes[a].aabb.distance(query) <= self.nodes[b].aabb.distance(query) {
                    (a, b)
                } else {
                    (b, a)
                };
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
            }
        }
        best
    }
}
