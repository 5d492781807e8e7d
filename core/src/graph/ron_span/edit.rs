//! `--set` edits on the span tree: a value put at a field path.

use super::tree::{Field, RonNode, RonValue};

impl RonNode {
    /// Replace the value at a path of struct fields (`["lens", "focal"]` in `(lens: (focal: 50))`),
    /// inserting missing fields, turning `()` into a struct, and looking through a one-item
    /// named tuple such as `Some((..))`, so `--set` can reach any field a user could write.
    /// Fails when a step of the path is not a struct; the message names that step.
    pub fn set_path(&mut self, path: &[String], value: RonNode) -> Result<(), String> {
        self.set_path_from(path, 0, value)
    }

    pub(super) fn set_path_from(
        &mut self,
        path: &[String],
        at: usize,
        value: RonNode,
    ) -> Result<(), String> {
        let Some(name) = path.get(at) else {
            *self = value;
            return Ok(());
        };
        if self.value == RonValue::Unit {
            self.value = RonValue::Struct {
                name: None,
                fields: Vec::new(),
            };
        }
        match &mut self.value {
            RonValue::Tuple {
                name: Some(_),
                items,
            } if items.len() == 1 => match items.first_mut() {
                Some(inner) => inner.set_path_from(path, at, value),
                None => Err(String::from("empty tuple")),
            },
            RonValue::Struct { fields, .. } => {
                if let Some(field) = fields.iter_mut().find(|f| &f.name == name) {
                    return field.value.set_path_from(path, at + 1, value);
                }
                let span = self.span.end..self.span.end;
                let mut new_value = RonNode::new(
                    RonValue::Struct {
                        name: None,
                        fields: Vec::new(),
                    },
                    span.clone(),
                );
                new_value.set_path_from(path, at + 1, value)?;
                fields.push(Field {
                    name: name.clone(),
                    name_span: span,
                    value: new_value,
                });
                Ok(())
            }
            _ => {
                let kind = self.kind();
                let what = if at == 0 {
                    "the params".to_string()
                } else {
                    format!("`{}`", path.get(..at).unwrap_or_default().join("."))
                };
                Err(format!("{what} is {kind}, not a struct with fields"))
            }
        }
    }
}
