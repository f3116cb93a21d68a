//! Binding uniform values: a [`Binding`] gives every uniform parameter of a surface a value
//! (its default, or one set by the user or a scene), checked against its type and range.
