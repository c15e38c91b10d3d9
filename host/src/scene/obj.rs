//! A small Wavefront OBJ reader: vertex positions and (fan-triangulated)
//! faces, with exact line numbers for every error.
//!
//! Understood statements: `v x y z [w]` (also `v x y z r g b`, the colour
//! extension; `w` and colours are ignored) and `f` with `i`, `i/t`, `i//n`
//! or `i/t/n` vertices, indices 1-based or negative (relative to the
//! vertices defined so far). Faces with more than three vertices are split
//! into a fan around their first vertex. `vt`, `vn`, `o`, `g`, `s`,
//! `usemtl`, `mtllib`, `l` and `p` lines are ignored (materials come from
//! the scene file); `#` starts a comment. Anything else is an error.

use glam::Vec3;

/// One triangle of a face: indices into [`ObjMesh::positions`] and the
/// 1-based line and column of the `f` statement it came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObjTriangle {
    pub indices: [u32; 3],
    pub line: usize,
    pub column: usize,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<ObjTriangle>,
}

/// A malformed line: 1-based line and column (of the offending token).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// Most vertex positions one OBJ file may define.
pub const MAX_OBJ_VERTICES: usize = 1 << 24;

/// Parses OBJ text. At most `max_triangles` triangles are accepted (the
/// caller's remaining budget); more is an error at the face that exceeds it.
pub fn parse_obj(text: &str, max_triangles: usize) -> Result<ObjMesh, ObjError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut mesh = ObjMesh::default();
    let mut face: Vec<u32> = Vec::new();
    for (index, raw_line) in text.lines().enumerate() {
        let line = index + 1;
        let content = match raw_line.find('#') {
            Some(hash) => &raw_line[..hash],
            None => raw_line,
        };
        let mut tokens = Tokens::new(content);
        let Some((keyword_column, keyword)) = tokens.next() else {
            continue;
        };
        let error = |column: usize, message: String| ObjError {
            line,
            column,
            message,
        };
        match keyword {
            "v" => {
                let mut values = [0.0f32; 3];
                let mut count = 0;
                let mut last_column = keyword_column;
                for (column, token) in tokens.by_ref() {
                    last_column = column;
                    if count < 3 {
                        values[count] = parse_coordinate(token)
                            .map_err(|why| error(column, format!("vertex coordinate {why}")))?;
                    } else {
                        parse_coordinate(token)
                            .map_err(|why| error(column, format!("vertex value {why}")))?;
                    }
                    count += 1;
                    if count > 7 {
                        return Err(error(column, "too many values on a `v` line".into()));
                    }
                }
                if !matches!(count, 3 | 4 | 6 | 7) {
                    return Err(error(
                        last_column,
                        format!(
                            "a `v` line needs x y z (optionally w, or r g b colours), found {count} value{}",
                            if count == 1 { "" } else { "s" }
                        ),
                    ));
                }
                if mesh.positions.len() >= MAX_OBJ_VERTICES {
                    return Err(error(
                        keyword_column,
                        format!("more than {MAX_OBJ_VERTICES} vertices in one OBJ file"),
                    ));
                }
                mesh.positions.push(Vec3::from_array(values));
            }
            "f" => {
                face.clear();
                for (column, token) in tokens.by_ref() {
                    let index = parse_face_vertex(token, mesh.positions.len())
                        .map_err(|why| error(column, format!("face vertex `{token}`: {why}")))?;
                    face.push(index);
                }
                if face.len() < 3 {
                    return Err(error(
                        keyword_column,
                        format!("a face needs at least 3 vertices, found {}", face.len()),
                    ));
                }
                let new = face.len() - 2;
                if mesh.triangles.len() + new > max_triangles {
                    return Err(error(
                        keyword_column,
                        format!("too many triangles: the limit is {max_triangles} for this mesh"),
                    ));
                }
                for i in 1..face.len() - 1 {
                    mesh.triangles.push(ObjTriangle {
                        indices: [face[0], face[i], face[i + 1]],
                        line,
                        column: keyword_column,
                    });
                }
            }
            "vt" | "vn" | "o" | "g" | "s" | "usemtl" | "mtllib" | "l" | "p" => {}
            other => {
                return Err(error(
                    keyword_column,
                    format!(
                        "unsupported OBJ statement `{}` (only v and f are read; vt, vn, o, g, s, usemtl, mtllib, l, p are ignored)",
                        truncate(other)
                    ),
                ));
            }
        }
    }
    Ok(mesh)
}

/// Whitespace-separated tokens with their 1-based character columns.
struct Tokens<'a> {
    rest: &'a str,
    column: usize,
}

impl<'a> Tokens<'a> {
    fn new(line: &'a str) -> Self {
        Tokens {
            rest: line,
            column: 1,
        }
    }
}

impl<'a> Iterator for Tokens<'a> {
    type Item = (usize, &'a str);

    fn next(&mut self) -> Option<(usize, &'a str)> {
        let start = self.rest.find(|c: char| !c.is_whitespace())?;
        self.column += self.rest[..start].chars().count();
        self.rest = &self.rest[start..];
        let end = self
            .rest
            .find(char::is_whitespace)
            .unwrap_or(self.rest.len());
        let token = &self.rest[..end];
        let column = self.column;
        self.column += token.chars().count();
        self.rest = &self.rest[end..];
        Some((column, token))
    }
}

/// Long garbage tokens are cut in messages.
fn truncate(token: &str) -> String {
    const MAX: usize = 40;
    if token.chars().count() <= MAX {
        token.to_string()
    } else {
        let cut: String = token.chars().take(MAX).collect();
        format!("{cut}…")
    }
}

fn parse_coordinate(token: &str) -> Result<f32, String> {
    let value: f64 = token
        .parse()
        .map_err(|_| format!("`{}` is not a number", truncate(token)))?;
    let single = value as f32;
    if !value.is_finite() {
        Err(format!("`{}` is not finite", truncate(token)))
    } else if !single.is_finite() {
        Err(format!("`{}` is out of the f32 range", truncate(token)))
    } else {
        Ok(single)
    }
}

/// The position index (0-based) of one `f` vertex: `i`, `i/t`, `i//n` or
/// `i/t/n`, with `vertex_count` vertices defined before this line.
fn parse_face_vertex(token: &str, vertex_count: usize) -> Result<u32, String> {
    let mut parts = token.split('/');
    let position = parts.next().unwrap_or("");
    let texture = parts.next();
    let normal = parts.next();
    if parts.next().is_some() {
        return Err("expected i, i/t, i//n or i/t/n".into());
    }
    match (texture, normal) {
        (None, _) => {}
        (Some(t), None) => check_reference(t, "texture")?,
        (Some(t), Some(n)) => {
            if !t.is_empty() {
                check_reference(t, "texture")?;
            }
            check_reference(n, "normal")?;
        }
    }
    let index: i64 = position
        .parse()
        .map_err(|_| "the position index is not an integer".to_string())?;
    let resolved = if index > 0 {
        (index - 1) as u64
    } else if index < 0 {
        let back = index.unsigned_abs();
        if back > vertex_count as u64 {
            return Err(format!(
                "relative index {index} reaches before the first vertex ({vertex_count} defined so far)"
            ));
        }
        vertex_count as u64 - back
    } else {
        return Err("index 0 is invalid (OBJ indices start at 1)".into());
    };
    if resolved >= vertex_count as u64 {
        return Err(format!(
            "index {index} is out of range: {vertex_count} vertices defined before this line"
        ));
    }
    Ok(resolved as u32)
}

/// Texture and normal references are not used, but must be well formed.
fn check_reference(part: &str, what: &str) -> Result<(), String> {
    match part.parse::<i64>() {
        Ok(0) => Err(format!(
            "{what} index 0 is invalid (OBJ indices start at 1)"
        )),
        Ok(_) => Ok(()),
        Err(_) => Err(format!("the {what} index is not an integer")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quad_with_negative_indices() {
        let mesh = parse_obj(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3/1 -2//2 -1/3/4\n",
            10,
        )
        .unwrap();
        assert_eq!(mesh.positions.len(), 4);
        assert_eq!(
            mesh.triangles,
            vec![
                ObjTriangle {
                    indices: [0, 1, 2],
                    line: 5,
                    column: 1
                },
                ObjTriangle {
                    indices: [0, 2, 3],
                    line: 5,
                    column: 1
                }
            ]
        );
    }

    #[test]
    fn errors_have_columns() {
        let e = parse_obj("v 0 0 0\nv 1 0 0\nf 1 2  3\n", 10).unwrap_err();
        assert_eq!((e.line, e.column), (3, 8));
        let e = parse_obj("v 0 x 0\n", 10).unwrap_err();
        assert_eq!((e.line, e.column), (1, 5));
        let e = parse_obj("  vx 1\n", 10).unwrap_err();
        assert_eq!((e.line, e.column), (1, 3));
    }
}
