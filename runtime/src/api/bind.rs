//! Binding a scene's materials to their shaders for the frame: compile each shader once,
//! choose the surface, turn the material's values into uniform values (a `{ direction }`
//! or `{ point }` into eye space, an `{ image }` into a texture) and per-object constants
//! for varyings. Errors are diagnostics with the material named.

use std::sync::Arc;

use glam::{DMat4, DVec3};
use ppsl_compiler::Compilation;
use ppsl_compiler::diag::{Code, Diagnostic, Diagnostics};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::{ConstValue, ParamKind, ParamRange, Surface, Type};
use ppsl_compiler::span::{SourceMap, Span};

use super::RenderError;
use crate::frame::material::{FrameMaterial, default_constants};
use crate::scene::{Material, ParamValue, ShaderSource};

/// Compiles and binds every material of a scene (in order); `world_to_eye` turns directions
/// and points into eye space.
pub fn bind_materials(
    materials: &[Material],
    world_to_eye: &DMat4,
) -> Result<Vec<FrameMaterial>, RenderError> {
    let mut compiled: Vec<(ShaderSource, Arc<Compilation>)> = Vec::new();
    let mut out = Vec::with_capacity(materials.len());
    for material in materials {
        let c = match compiled.iter().find(|(s, _)| *s == material.shader) {
            Some((_, c)) => Arc::clone(c),
            None => {
                let c = Arc::new(match &material.shader {
                    ShaderSource::Path(p) => ppsl_compiler::compile_path(p),
                    ShaderSource::Text { name, text } => ppsl_compiler::compile_source(name, text),
                });
                compiled.push((material.shader.clone(), Arc::clone(&c)));
                c
            }
        };
        out.push(bind_one(material, &c, world_to_eye)?);
    }
    Ok(out)
}

fn error(c: &Compilation, diagnostics: Diagnostics) -> RenderError {
    RenderError {
        diagnostics,
        sources: c.sources.clone(),
    }
}

/// An error about `material` with no place in a shader: it points at the start of the
/// shader's file and names the material.
fn material_error(c: &Compilation, material: &Material, message: String) -> RenderError {
    let mut sources = c.sources.clone();
    let span = if sources.files().next().is_some() {
        Span::new(ppsl_compiler::span::FileId(0), 0, 0)
    } else {
        let id = sources.add_text(format!("material `{}`", material.name), "");
        Span::new(id, 0, 0)
    };
    let mut diagnostics = Diagnostics::new();
    diagnostics.push(Diagnostic::new(
        Code::BadMaterial,
        span,
        format!("material `{}`: {message}", material.name),
    ));
    RenderError {
        diagnostics,
        sources,
    }
}

fn bind_one(
    material: &Material,
    c: &Compilation,
    world_to_eye: &DMat4,
) -> Result<FrameMaterial, RenderError> {
    let Some(module) = &c.module else {
        return Err(error(c, c.diagnostics.clone()));
    };
    let surface: &Surface = match (&material.surface, module.surfaces.as_slice()) {
        (Some(name), all) => all.iter().find(|s| &s.name == name).ok_or_else(|| {
            material_error(c, material, format!("the shader has no surface `{name}`"))
        })?,
        (None, [only]) => only,
        (None, all) => {
            let names: Vec<&str> = all.iter().map(|s| s.name.as_str()).collect();
            return Err(material_error(
                c,
                material,
                format!(
                    "the shader has {} surfaces ({}): name one with `surface`",
                    all.len(),
                    names.join(", ")
                ),
            ));
        }
    };
    let mut overrides = Vec::new();
    let mut constants = default_constants(surface);
    let mut images = Vec::new();
    for param in &material.params {
        let Some(p) = surface.param_index(&param.name) else {
            return Err(material_error(
                c,
                material,
                format!(
                    "`{}` is not a parameter of the surface `{}`",
                    param.name, surface.name
                ),
            ));
        };
        let decl = &surface.params[p];
        if let ParamValue::Image(path) = &param.value {
            if decl.ty != Type::Texture {
                return Err(material_error(
                    c,
                    material,
                    format!("`{}` is a {}, not a texture", decl.name, decl.ty),
                ));
            }
            let texture =
                crate::textures::load_png(path).map_err(|e| material_error(c, material, e))?;
            images.push((p, texture));
            continue;
        }
        let value =
            const_value(&param.value, decl.ty, decl.range, world_to_eye).ok_or_else(|| {
                material_error(
                    c,
                    material,
                    format!(
                        "the value of `{}` does not fit its type {}",
                        decl.name, decl.ty
                    ),
                )
            })?;
        match decl.kind {
            ParamKind::Uniform => overrides.push((param.name.clone(), value)),
            ParamKind::Varying => constants[p] = Some(value.components()),
        }
    }
    let binding = Binding::new(surface, &overrides).map_err(|errors| {
        let mut d = Diagnostics::new();
        for e in errors.iter().filter_map(|e| e.to_diagnostic()) {
            d.push(e);
        }
        error(c, d)
    })?;
    let textures = crate::textures::table(surface, &binding, &images);
    Ok(FrameMaterial {
        name: material.name.clone(),
        surface: Arc::new(surface.clone()),
        binding,
        textures: Arc::new(textures),
        constants,
    })
}

/// A material value as a value of type `ty`, or `None` when it does not fit.
fn const_value(
    value: &ParamValue,
    ty: Type,
    range: Option<ParamRange>,
    world_to_eye: &DMat4,
) -> Option<ConstValue> {
    let vec3 = |v: DVec3| {
        let v = if range == Some(ParamRange::Unit) {
            v.normalize_or_zero()
        } else {
            v
        };
        ConstValue::Vec3(v.to_array())
    };
    Some(match (value, ty) {
        (ParamValue::Bool(b), Type::Bool) => ConstValue::Bool(*b),
        (ParamValue::Number(x), Type::Int) if x.fract() == 0.0 && x.abs() < 2f64.powi(53) => {
            ConstValue::Int(*x as i64)
        }
        (ParamValue::Number(x), Type::Float) => ConstValue::Float(*x),
        (ParamValue::Vec2(v), Type::Vec2) => ConstValue::Vec2(*v),
        (ParamValue::Vec3(v), Type::Vec3) => ConstValue::Vec3(*v),
        (ParamValue::Direction(v), Type::Vec3) => {
            vec3(world_to_eye.transform_vector3(DVec3::from(*v)))
        }
        (ParamValue::Point(v), Type::Vec3) => vec3(world_to_eye.transform_point3(DVec3::from(*v))),
        _ => return None,
    })
}

/// A source map holding one empty file named `name`, and a span in it: the place of an
/// error that has no place in any file.
pub fn nowhere(name: &str) -> (SourceMap, Span) {
    let mut sources = SourceMap::new();
    let id = sources.add_text(name, "");
    (sources, Span::new(id, 0, 0))
}
