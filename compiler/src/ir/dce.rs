//! Dead-value removal: keeps the values a surface's output depends on, in their order,
//! renumbered, with their spans. Sema runs it after lowering; specialization and the
//! machine backend's rewrites run it after rebuilding a surface.

use super::{Arena, Handle, Surface, Value};

/// Per value: whether the output depends on it (one backward pass: operands precede users).
pub fn live_values(surface: &Surface) -> Vec<bool> {
    let mut live = vec![false; surface.values.len()];
    live[surface.output.index()] = true;
    for (h, v) in surface.values.iter().rev() {
        if live[h.index()] {
            for op in v.expr.operands() {
                live[op.index()] = true;
            }
        }
    }
    live
}

pub fn remove_dead_values(surface: Surface) -> Surface {
    let n = surface.values.len();
    let live = live_values(&surface);
    let mut renumbered: Vec<Option<Handle<Value>>> = vec![None; n];
    let mut values = Arena::new();
    for (h, v) in surface.values.iter() {
        if !live[h.index()] {
            continue;
        }
        let map = |op: Handle<Value>| renumbered[op.index()].expect("operands precede users");
        let expr = v.expr.map_operands(map);
        let new = values.append(
            Value {
                expr,
                ty: v.ty,
                uniformity: v.uniformity,
            },
            surface.values.span(h),
        );
        renumbered[h.index()] = Some(new);
    }
    let output = renumbered[surface.output.index()].expect("the output is live");
    Surface {
        values,
        output,
        ..surface
    }
}
