//! Narrow phase: exact contact geometry of a candidate pair, one file per shape pair, and
//! [`dispatch`]: which of them an object's kind takes.

mod contact_poly_edge;
mod contact_poly_plane;
mod contact_poly_poly;
mod contact_sphere_cone;
mod contact_sphere_cylinder;
mod contact_sphere_plane;
mod contact_sphere_poly;
mod contact_sphere_polygon;
mod contact_sphere_sphere;
mod contact_sphere_triangle;
pub mod dispatch;
#[cfg(test)]
pub(crate) mod test_shapes;

pub use contact_poly_edge::{contact_segment_poly, SegmentContacts};
pub use contact_poly_plane::contact_poly_plane;
pub use contact_poly_poly::{contact_poly_poly, contact_poly_poly_lanes, edge_faces, poly_poly_apart};
pub use contact_sphere_cone::{contact_point_cone, contact_sphere_cone};
pub use contact_sphere_cylinder::{contact_point_cylinder, contact_sphere_cylinder};
pub use contact_sphere_plane::contact_sphere_plane;
pub use contact_sphere_poly::contact_sphere_poly;
pub use contact_sphere_polygon::{
    closest_point_polygon, contact_point_polygon, contact_sphere_polygon, polygon_normal,
};
pub use contact_sphere_sphere::contact_sphere_sphere;
pub use contact_sphere_triangle::{
    closest_point_triangle, contact_point_triangle, contact_sphere_mesh, contact_sphere_triangle, Region,
};

use crate::math::{Real, Vec3};

/// Contact geometry seen from body i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Unit normal pointing from the other body towards body i (direction of the
    /// repulsive force on i).
    pub normal: Vec3,
    /// Penetration depth (m), > 0.
    pub depth: Real,
    /// Lever arm from the centre of i to the contact point.
    pub arm_i: Vec3,
    /// Lever arm from the centre of the other body to the contact point.
    pub arm_j: Vec3,
}

/// The empty contact, for initialising output buffers.
pub const NO_CONTACT: Contact = Contact { normal: Vec3::ZERO, depth: 0.0, arm_i: Vec3::ZERO, arm_j: Vec3::ZERO };

impl Contact {
    /// The same contact seen from the other body: normal negated, lever arms swapped.
    #[inline(always)]
    pub fn flipped(self) -> Contact {
        Contact { normal: -self.normal, depth: self.depth, arm_i: self.arm_j, arm_j: self.arm_i }
    }
}
