//! Constants: `const` declarations of the file and of a machine, evaluated to integers and
//! booleans before anything else is checked.

use crate::ast::{self, BinOp, ExprKind, UnOp};
use crate::diag::{Diagnostic, Span};
use std::collections::HashMap;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum ConstVal {
    Int(i64),
    Bool(bool),
}

pub(super) fn eval_const_decl(
    c: &ast::ConstDecl,
    env: &HashMap<String, (ConstVal, Span)>,
    diags: &mut Vec<Diagnostic>,
) -> Option<ConstVal> {
    let v = eval_const(&c.value, env, diags)?;
    match (c.ty.as_ref().map(|t| t.name.as_str()), v) {
        (None, v) => Some(v),
        (Some("bool"), ConstVal::Bool(_)) => Some(v),
        (
            Some(
                t @ ("u8" | "u16" | "u32" | "u64" | "usize" | "i8" | "i16" | "i32" | "i64"
                | "isize"),
            ),
            ConstVal::Int(i),
        ) => {
            let (lo, hi): (i128, i128) = match t {
                "u8" => (0, u8::MAX as i128),
                "u16" => (0, u16::MAX as i128),
                "u32" => (0, u32::MAX as i128),
                "u64" | "usize" => (0, u64::MAX as i128),
                "i8" => (i8::MIN as i128, i8::MAX as i128),
                "i16" => (i16::MIN as i128, i16::MAX as i128),
                "i32" => (i32::MIN as i128, i32::MAX as i128),
                _ => (i64::MIN as i128, i64::MAX as i128),
            };
            if (i as i128) < lo || (i as i128) > hi {
                diags.push(Diagnostic::error(
                    c.value.span,
                    format!(
                        "the value {i} of `{}` does not fit its type `{t}`",
                        c.name.name
                    ),
                ));
                None
            } else {
                Some(v)
            }
        }
        (Some(t), _)
            if ![
                "bool", "u8", "u16", "u32", "u64", "usize", "i8", "i16", "i32", "i64", "isize",
            ]
            .contains(&t) =>
        {
            diags.push(Diagnostic::error(
                c.ty.as_ref().unwrap().span,
                format!("unknown constant type `{t}`; expected an integer type or `bool`"),
            ));
            None
        }
        (Some(t), _) => {
            diags.push(Diagnostic::error(
                c.value.span,
                format!("the value of `{}` does not fit its type `{t}`", c.name.name),
            ));
            None
        }
    }
}

pub(super) fn eval_const(
    e: &ast::Expr,
    env: &HashMap<String, (ConstVal, Span)>,
    diags: &mut Vec<Diagnostic>,
) -> Option<ConstVal> {
    let int = |v: Option<ConstVal>, span: Span, diags: &mut Vec<Diagnostic>| match v {
        Some(ConstVal::Int(i)) => Some(i),
        Some(ConstVal::Bool(_)) => {
            diags.push(Diagnostic::error(span, "expected an integer constant"));
            None
        }
        None => None,
    };
    match &e.kind {
        ExprKind::Int(i) => Some(ConstVal::Int(*i)),
        ExprKind::Bool(b) => Some(ConstVal::Bool(*b)),
        ExprKind::Path(p) if p.len() == 1 => match env.get(&p[0].name) {
            Some((v, _)) => Some(*v),
            None => {
                diags.push(Diagnostic::error(
                    e.span,
                    format!("`{}` is not a constant", p[0].name),
                ));
                None
            }
        },
        ExprKind::Unary(UnOp::Neg, a) => {
            let a = int(eval_const(a, env, diags), a.span, diags)?;
            Some(ConstVal::Int(a.checked_neg()?))
        }
        ExprKind::Binary(
            op @ (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Mod | BinOp::Div),
            a,
            b,
        ) => {
            let x = int(eval_const(a, env, diags), a.span, diags);
            let y = int(eval_const(b, env, diags), b.span, diags);
            let (x, y) = (x?, y?);
            if *op == BinOp::Mod && y <= 0 {
                diags.push(Diagnostic::error(
                    b.span,
                    "the divisor of `%` must be a positive constant",
                ));
                return None;
            }
            if *op == BinOp::Div && y == 0 {
                diags.push(Diagnostic::error(b.span, "division by zero"));
                return None;
            }
            let r = match op {
                BinOp::Add => x.checked_add(y),
                BinOp::Sub => x.checked_sub(y),
                BinOp::Mul => x.checked_mul(y),
                // Rounds toward zero.
                BinOp::Div => x.checked_div(y),
                _ => x.checked_rem_euclid(y),
            };
            match r {
                Some(r) => Some(ConstVal::Int(r)),
                None => {
                    diags.push(Diagnostic::error(e.span, "constant overflows"));
                    None
                }
            }
        }
        _ => {
            diags.push(Diagnostic::error(
                e.span,
                "expected a constant expression (integers, constants, `+`, `-`, `*`, `/`, `%`)",
            ));
            None
        }
    }
}

pub(super) fn quiet_const(
    e: &ast::Expr,
    consts: &HashMap<String, (ConstVal, Span)>,
) -> Option<ConstVal> {
    let mut sink = Vec::new();
    match &e.kind {
        ExprKind::Int(_)
        | ExprKind::Unary(UnOp::Neg, _)
        | ExprKind::Binary(BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Mod, ..) => {
            eval_const(e, consts, &mut sink)
        }
        ExprKind::Path(p) if p.len() == 1 => consts.get(&p[0].name).map(|(v, _)| *v),
        _ => None,
    }
}
