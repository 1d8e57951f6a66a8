//! Link geometry from URDF `<visual>` and `<collision>` elements, with mesh
//! URIs resolved the ROS way: `package://NAME/…` against the package search
//! path (the `--package-path` folders, then `ROS_PACKAGE_PATH`, then the
//! folders above the URDF, where a package folder named NAME usually sits),
//! `file://…` as an absolute path, anything else relative to the URDF's
//! folder. A resolved path must stay inside the folder it was resolved
//! against (no `..` escapes).
//!
//! Meshes are only located here; the collision module loads them when it
//! needs them, so kinematics-only work never parses mesh files.

use std::path::{Component, Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::scene::keyframes::rpy_to_rotation;

/// The environment variable listing ROS package folders (like `PATH`).
pub const ROS_PACKAGE_PATH: &str = "ROS_PACKAGE_PATH";

/// A geometric primitive or a mesh file, in its own frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box with these half extents, m.
    Box {
        /// Half extents along x, y, z.
        half_extents: Vector3<f64>,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A cylinder along z, centred on the origin.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Half of its length, m.
        half_length: f64,
    },
    /// A capsule along z, centred on the origin.
    Capsule {
        /// Radius, m.
        radius: f64,
        /// Half the distance between the hemisphere centres, m.
        half_length: f64,
    },
    /// A triangle mesh file (STL, COLLADA or OBJ), scaled per axis.
    Mesh {
        /// The resolved file.
        file: PathBuf,
        /// Scale per axis.
        scale: Vector3<f64>,
        /// Collide as the convex hull of its vertices.
        convex_hull: bool,
    },
}

/// One `<visual>` or `<collision>` element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkGeometry {
    /// The shape's frame in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub shape: Shape,
}

/// Where `package://` URIs are looked up.
#[derive(Debug, Clone, Default)]
pub struct PackagePath {
    /// Folders that hold packages (each package is a subfolder named after it).
    pub roots: Vec<PathBuf>,
}

impl PackagePath {
    /// The `--package-path` folders given, then those of `ROS_PACKAGE_PATH`.
    pub fn new(from_command_line: &[PathBuf]) -> Self {
        let mut roots = from_command_line.to_vec();
        if let Some(value) = std::env::var_os(ROS_PACKAGE_PATH) {
            roots.extend(std::env::split_paths(&value).filter(|p| !p.as_os_str().is_empty()));
        }
        PackagePath { roots }
    }

    /// Resolves a URDF mesh URI for the URDF file `urdf`.
    pub fn resolve(&self, uri: &str, urdf: &Path) -> Result<PathBuf, String> {
        let urdf_dir = urdf.parent().unwrap_or(Path::new("."));
        if let Some(rest) = uri.strip_prefix("package://") {
            // `package:///name/…` appears in published models: same thing.
            let rest = rest.trim_start_matches('/');
            let (package, inside) = rest
                .split_once('/')
                .ok_or_else(|| format!("`{uri}` names no file in the package"))?;
            let inside = relative(inside).ok_or_else(|| format!("`{uri}` leaves its package"))?;
            // A root may hold the package, or be the package folder itself;
            // the URDF's own ancestors are tried last.
            let ancestors = urdf_dir.ancestors().map(Path::to_path_buf);
            let candidates = self.roots.iter().cloned().chain(ancestors);
            let mut searched = Vec::new();
            for root in candidates {
                for folder in [root.join(package), root.clone()] {
                    let is_package = folder.file_name().is_some_and(|n| n == package);
                    if is_package && folder.join(&inside).is_file() {
                        return Ok(folder.join(&inside));
                    }
                }
                searched.push(root.display().to_string());
            }
            return Err(format!(
                "cannot find `{inside}` of package `{package}` (searched {}); add the folder that holds \
                 `{package}` with --package-path or ROS_PACKAGE_PATH",
                searched.join(", "),
                inside = inside.display()
            ));
        }
        let path = match uri.strip_prefix("file://") {
            Some(absolute) => PathBuf::from(absolute),
            None => urdf_dir
                .join(relative(uri).ok_or_else(|| format!("`{uri}` leaves the URDF's folder"))?),
        };
        if path.is_file() {
            Ok(path)
        } else {
            Err(format!("mesh file {} does not exist", path.display()))
        }
    }
}

/// `path` as a relative path without `..`, `.` or root parts, or `None`.
fn relative(path: &str) -> Option<PathBuf> {
    let path = Path::new(path);
    let mut clean = PathBuf::new();
    for part in path.components() {
        match part {
            Component::Normal(p) => clean.push(p),
            Component::CurDir => {}
            _ => return None,
        }
    }
    (!clean.as_os_str().is_empty()).then_some(clean)
}

/// The largest coordinate or size, m, that the collision geometry (f32)
/// takes: beyond it f32 rounds positions by more than a millimetre, and the
/// contact queries lose their footing.
pub const MAX_EXTENT: f64 = 1.0e4;

/// The smallest shape size, m (a micrometre).
pub const MIN_SIZE: f64 = 1.0e-6;

/// Whether `v` is a shape size the collision geometry represents: finite,
/// from [`MIN_SIZE`] to [`MAX_EXTENT`].
pub fn representable_size(v: f64) -> bool {
    (MIN_SIZE..=MAX_EXTENT).contains(&v)
}

/// Whether `v` is a coordinate the collision geometry represents: finite
/// and at most [`MAX_EXTENT`] from the origin.
pub fn representable_coordinate(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_EXTENT
}

/// Converts a URDF geometry, resolving mesh files; `element` names the
/// URDF element for errors.
pub fn link_geometry(
    origin: &urdf_rs::Pose,
    geometry: &urdf_rs::Geometry,
    packages: &PackagePath,
    urdf: &Path,
    element: &str,
) -> Result<LinkGeometry, String> {
    let (xyz, rpy) = (origin.xyz.0, origin.rpy.0);
    if !(xyz.iter().all(|v| representable_coordinate(*v)) && rpy.iter().all(|v| v.is_finite())) {
        return Err(format!(
            "{element} <origin>: xyz {xyz:?} rpy {rpy:?} must be finite, xyz within {MAX_EXTENT} m"
        ));
    }
    let positive = |values: &[f64]| values.iter().all(|v| representable_size(*v));
    let shape = match geometry {
        urdf_rs::Geometry::Box { size } if positive(&size.0) => Shape::Box {
            half_extents: Vector3::from(size.0) / 2.0,
        },
        urdf_rs::Geometry::Sphere { radius } if positive(&[*radius]) => {
            Shape::Sphere { radius: *radius }
        }
        urdf_rs::Geometry::Cylinder { radius, length } if positive(&[*radius, *length]) => {
            Shape::Cylinder {
                radius: *radius,
                half_length: length / 2.0,
            }
        }
        urdf_rs::Geometry::Capsule { radius, length }
            if positive(&[*radius]) && (*length == 0.0 || positive(&[*length])) =>
        {
            Shape::Capsule {
                radius: *radius,
                half_length: length / 2.0,
            }
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
            // Negative factors mirror the mesh, as published models do.
            if scale.iter().any(|v| !(representable_size(v.abs()))) {
                return Err(format!(
                    "{element} <mesh filename=\"{filename}\">: scale {scale:?} must be finite and non-zero"
                ));
            }
            let file = packages
                .resolve(filename, urdf)
                .map_err(|e| format!("{element} <mesh filename=\"{filename}\">: {e}"))?;
            Shape::Mesh {
                file,
                scale: Vector3::from(scale),
                convex_hull: false,
            }
        }
        other => {
            return Err(format!(
                "{element}: the sizes of {other:?} must be from {MIN_SIZE} to {MAX_EXTENT} m"
            ));
        }
    };
    Ok(LinkGeometry {
        origin: Isometry3::from_parts(Translation3::from(xyz), rpy_to_rotation(rpy)),
        shape,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A package tree: root/my_robot/{urdf/r.urdf, meshes/arm.stl}.
    fn tree(name: &str) -> (PathBuf, PathBuf) {
        let root =
            std::env::temp_dir().join(format!("gantry-packages-{name}-{}", std::process::id()));
        let package = root.join("my_robot");
        std::fs::create_dir_all(package.join("urdf")).unwrap();
        std::fs::create_dir_all(package.join("meshes")).unwrap();
        std::fs::write(package.join("meshes/arm.stl"), "solid x\nendsolid x\n").unwrap();
        std::fs::write(root.join("secret.stl"), "solid x\nendsolid x\n").unwrap();
        (root, package.join("urdf/r.urdf"))
    }

    #[test]
    fn package_uris_resolve_through_the_search_path_and_the_urdf_ancestors() {
        let (root, urdf) = tree("resolve");
        let expected = root.join("my_robot/meshes/arm.stl");
        // From the URDF's own ancestors, with no search path at all.
        let none = PackagePath::default();
        assert_eq!(
            none.resolve("package://my_robot/meshes/arm.stl", &urdf)
                .unwrap(),
            expected
        );
        // From an explicit root, for a URDF kept elsewhere.
        let elsewhere = std::env::temp_dir().join("gantry-elsewhere.urdf");
        let explicit = PackagePath {
            roots: vec![root.clone()],
        };
        assert_eq!(
            explicit
                .resolve("package://my_robot/meshes/arm.stl", &elsewhere)
                .unwrap(),
            expected
        );
        // Relative to the URDF's folder.
        assert_eq!(
            none.resolve("../meshes/arm.stl", &urdf).unwrap_err(),
            "`../meshes/arm.stl` leaves the URDF's folder"
        );
        assert_eq!(
            none.resolve(&format!("file://{}", expected.display()), &urdf)
                .unwrap(),
            expected
        );
    }

    #[test]
    fn uris_cannot_escape_their_package_and_missing_packages_say_where_they_looked() {
        let (root, urdf) = tree("escape");
        let none = PackagePath::default();
        let e = none
            .resolve("package://my_robot/../secret.stl", &urdf)
            .unwrap_err();
        assert!(e.contains("leaves its package"), "{e}");
        let e = PackagePath { roots: vec![root] }
            .resolve("package://other_robot/a.stl", &urdf)
            .unwrap_err();
        assert!(
            e.contains("cannot find `a.stl` of package `other_robot`")
                && e.contains("--package-path"),
            "{e}"
        );
    }
}
