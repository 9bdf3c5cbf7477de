//! `[[shapes]]`: spheres, quads, meshes (inline or from files), their
//! transforms and view-axis depth ranges.

use super::*;

impl Ctx {
    pub(super) fn shape(
        &self,
        path: &KeyPath,
        s: &scene_file::ShapeDesc,
        mat_ids: &HashMap<String, u32>,
        d: &SceneDescription,
    ) -> R<ShapePlan> {
        let kind = self.required(&path.key("type"), &s.kind, "a shape")?;
        let kind = self.choice(&path.key("type"), kind, &["sphere", "quad", "mesh"])?;
        const COMMON: [&str; 5] = ["name", "material", "translate", "rotate", "scale"];
        fn with(extra: &[&'static str]) -> Vec<&'static str> {
            COMMON.iter().chain(extra).copied().collect()
        }
        let m = self.required(&path.key("material"), &s.material, "a shape")?;
        let material = *mat_ids.get(m).ok_or_else(|| {
            self.err(
                &path.key("material"),
                format!(
                    "unknown material '{m}' (materials defined: {})",
                    list(d.materials.keys())
                ),
            )
        })?;
        let translate = self.vec3(&path.key("translate"), s.translate.unwrap_or([0.0; 3]))?;
        let rotate = self.vec3(&path.key("rotate"), s.rotate.unwrap_or([0.0; 3]))?;
        let scale = match &s.scale {
            None => Vec3::ONE,
            Some(ScaleValue::Uniform(k)) => Vec3::splat(self.finite(&path.key("scale"), *k)?),
            Some(ScaleValue::PerAxis(v)) => self.vec3(&path.key("scale"), *v)?,
        };
        if scale.min_element().abs() < 1e-12 || scale.abs().min_element() == 0.0 {
            return Err(self.err(&path.key("scale"), "must not be zero on any axis"));
        }
        let transform = Transform::from_srt(scale, rotate, translate)
            .ok_or_else(|| {
                self.err(
                    &path.key("scale"),
                    "gives a singular or out-of-range transform (each scale component must be non-zero, and the transform finite)",
                )
            })?;
        let kind = match kind {
            "sphere" => {
                self.only_keys(path, kind, &with(&["center", "radius"]))?;
                let r = self.required(&path.key("radius"), &s.radius, "a sphere")?;
                let radius = self.positive(&path.key("radius"), *r)?;
                let center = self.vec3(&path.key("center"), s.center.unwrap_or([0.0; 3]))?;
                let sa = scale.abs();
                if (sa.max_element() - sa.min_element()) > 1e-6 * sa.max_element() {
                    return Err(self.err(&path.key("scale"), "a sphere needs a uniform scale"));
                }
                let (center, radius) = (transform.point(center), radius * sa.x);
                self.in_world(
                    path,
                    [center - Vec3::splat(radius), center + Vec3::splat(radius)],
                )?;
                ShapeKind::Sphere { center, radius }
            }
            "quad" => {
                self.only_keys(path, kind, &with(&["corner", "edge_u", "edge_v"]))?;
                let c = self.vec3(
                    &path.key("corner"),
                    *self.required(&path.key("corner"), &s.corner, "a quad")?,
                )?;
                let u = self.vec3(
                    &path.key("edge_u"),
                    *self.required(&path.key("edge_u"), &s.edge_u, "a quad")?,
                )?;
                let v = self.vec3(
                    &path.key("edge_v"),
                    *self.required(&path.key("edge_v"), &s.edge_v, "a quad")?,
                )?;
                if u.cross(v).length() <= 1e-12 {
                    return Err(self.err(
                        &path.key("edge_v"),
                        "edge_u and edge_v must not be parallel or zero",
                    ));
                }
                let (corner, u, v) = (transform.point(c), transform.vector(u), transform.vector(v));
                self.in_world(path, [corner, corner + u, corner + v, corner + u + v])?;
                ShapeKind::Quad { corner, u, v }
            }
            _ => {
                self.only_keys(
                    path,
                    kind,
                    &with(&["file", "positions", "indices", "normals", "uvs"]),
                )?;
                match (&s.file, &s.positions) {
                    (Some(f), None) => {
                        for k in ["indices", "normals", "uvs"] {
                            if self.locator.keys(path).iter().any(|x| x == k) {
                                return Err(self.err(&path.key(k), "cannot be combined with file"));
                            }
                        }
                        ShapeKind::MeshFile {
                            file: self.asset_path(f),
                        }
                    }
                    (None, Some(_)) => ShapeKind::MeshInline(self.inline_mesh(path, s)?),
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            &path.key("positions"),
                            "give either file or positions, not both",
                        ));
                    }
                    (None, None) => {
                        return Err(self.err(
                            &path.key("file"),
                            "missing: a mesh needs file or positions + indices",
                        ));
                    }
                }
            }
        };
        Ok(ShapePlan {
            kind,
            transform,
            info: ShapeInfo {
                name: s.name.clone(),
                material,
            },
            key: path.clone(),
        })
    }

    pub(super) fn inline_mesh(&self, path: &KeyPath, s: &scene_file::ShapeDesc) -> R<Mesh> {
        let pos = s.positions.as_ref().unwrap();
        let idx = self.required(&path.key("indices"), &s.indices, "an inline mesh")?;
        let positions = pos
            .iter()
            .enumerate()
            .map(|(i, p)| self.vec3(&path.key("positions").index(i), *p))
            .collect::<R<Vec<_>>>()?;
        let mut indices = Vec::with_capacity(idx.len());
        for (i, t) in idx.iter().enumerate() {
            let mut tri = [0u32; 3];
            for k in 0..3 {
                if t[k] < 0 || t[k] as usize >= positions.len() {
                    return Err(self.err(
                        &path.key("indices").index(i),
                        format!(
                            "vertex index {} is out of range (mesh has {} positions)",
                            t[k],
                            positions.len()
                        ),
                    ));
                }
                tri[k] = t[k] as u32;
            }
            indices.push(tri);
        }
        if indices.is_empty() {
            return Err(self.err(&path.key("indices"), "a mesh needs at least one triangle"));
        }
        let normals = match &s.normals {
            None => Vec::new(),
            Some(n) => {
                if n.len() != positions.len() {
                    return Err(self.err(
                        &path.key("normals"),
                        format!("has {} entries, positions has {}", n.len(), positions.len()),
                    ));
                }
                n.iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let v = self.vec3(&path.key("normals").index(i), *v)?;
                        v.try_normalize().ok_or_else(|| {
                            self.err(&path.key("normals").index(i), "must not be zero")
                        })
                    })
                    .collect::<R<Vec<_>>>()?
            }
        };
        let uvs = match &s.uvs {
            None => Vec::new(),
            Some(u) => {
                if u.len() != positions.len() {
                    return Err(self.err(
                        &path.key("uvs"),
                        format!("has {} entries, positions has {}", u.len(), positions.len()),
                    ));
                }
                u.iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let p = path.key("uvs").index(i);
                        Ok(Vec2::new(self.finite(&p, v[0])?, self.finite(&p, v[1])?))
                    })
                    .collect::<R<Vec<_>>>()?
            }
        };
        Ok(Mesh {
            positions,
            normals,
            uvs,
            indices,
        })
    }
}

/// Nearest and farthest view-axis depth of a shape (exact for spheres;
/// over the corners / vertices for quads and meshes, which is exact for
/// flat faces).
pub(super) fn shape_depth_range(camera: &Camera, s: &ShapePlan, assets: &Assets) -> (f32, f32) {
    let over = |pts: &mut dyn Iterator<Item = Vec3>| {
        pts.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| {
            let z = camera.depth(p);
            (a.min(z), b.max(z))
        })
    };
    match &s.kind {
        ShapeKind::Sphere { center, radius } => {
            let z = camera.depth(*center);
            (z - radius, z + radius)
        }
        ShapeKind::Quad { corner, u, v } => {
            over(&mut [*corner, *corner + *u, *corner + *v, *corner + *u + *v].into_iter())
        }
        ShapeKind::MeshFile { file } => over(
            &mut assets.meshes[file]
                .positions
                .iter()
                .map(|p| s.transform.point(*p)),
        ),
        ShapeKind::MeshInline(m) => over(&mut m.positions.iter().map(|p| s.transform.point(*p))),
    }
}
