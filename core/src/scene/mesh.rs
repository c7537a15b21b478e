//! Indexed triangle meshes: shared vertex positions (world coordinates, `f64`) and triangles as
//! index triples.

use glam::DVec3;

/// An indexed triangle mesh. A triangle's normal is `(v1 - v0) x (v2 - v0)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Triangles: indices into `positions`.
    pub indices: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// The vertices of triangle `i`.
    #[inline]
    pub fn triangle(&self, i: usize) -> [DVec3; 3] {
        self.indices[i].map(|k| self.positions[k as usize])
    }

    /// Every triangle's vertices, in order.
    pub fn triangles(&self) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        (0..self.indices.len()).map(|i| self.triangle(i))
    }

    /// The mesh with every position mapped by `f`.
    pub fn mapped(mut self, f: impl Fn(DVec3) -> DVec3) -> TriangleMesh {
        for p in &mut self.positions {
            *p = f(*p);
        }
        self
    }
}
