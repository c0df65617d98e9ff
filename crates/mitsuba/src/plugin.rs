//! Plugins: an object element (`<bsdf type="diffuse">`) with its properties and nested
//! objects, `<ref>`s resolved. Mapping code asks for each parameter by name and type;
//! [`Plugin::finish`] then rejects whatever it did not ask for, naming the element, its
//! line and the parameters that plugin supports, so that nothing in a file is silently
//! ignored.

use crate::error::MitsubaError;
use crate::spectrum;
use crate::transform;
use crate::xml::{Document, Element};
use glam::{DMat4, DVec3};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::PathBuf;

/// The tags of properties (values); every other tag is an object.
const PROPERTY_TAGS: [&str; 9] = [
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "spectrum",
    "point",
    "vector",
    "transform",
];

/// Elements with an `id`, for `<ref>`.
pub struct Ids<'a> {
    by_id: HashMap<&'a str, &'a Element>,
    /// The document, for file lookup.
    pub doc: &'a Document,
}

impl<'a> Ids<'a> {
    /// Every element of `doc` that has an `id`; a repeated id is an error.
    pub fn new(doc: &'a Document) -> Result<Self, MitsubaError> {
        fn walk<'a>(
            e: &'a Element,
            map: &mut HashMap<&'a str, &'a Element>,
        ) -> Result<(), MitsubaError> {
            if e.tag != "ref" {
                if let Some(id) = e.attr("id") {
                    if let Some(first) = map.insert(id, e) {
                        return Err(e.error(format!(
                            "id \"{id}\" is already the id of the element at {}",
                            first.at
                        )));
                    }
                }
            }
            e.children.iter().try_for_each(|c| walk(c, map))
        }
        let mut by_id = HashMap::new();
        walk(&doc.root, &mut by_id)?;
        Ok(Self { by_id, doc })
    }

    fn get(&self, r: &'a Element) -> Result<&'a Element, MitsubaError> {
        let id = r.required("id")?;
        self.by_id
            .get(id)
            .copied()
            .ok_or_else(|| r.error(format!("no element has id \"{id}\"")))
    }
}

/// A colour parameter: a constant RGB or a texture plugin.
pub enum Colour<'a> {
    /// `<rgb>`, `<spectrum>` or `<float>`.
    Rgb([f32; 3]),
    /// A nested or referenced `<texture>`.
    Texture(&'a Plugin<'a>),
}

/// An object element and what it holds.
pub struct Plugin<'a> {
    /// The element (a `<ref>`'s target for a referenced object).
    pub el: &'a Element,
    /// The name its parent gives it (`name` on the element or on the `<ref>`).
    pub name: Option<&'a str>,
    /// The element where it is used (the `<ref>`, or `el`).
    pub used_at: &'a Element,
    props: Vec<&'a Element>,
    objects: Vec<Plugin<'a>>,
    asked: RefCell<Vec<String>>,
    files: &'a Document,
}

impl<'a> Plugin<'a> {
    /// The plugin of object element `el` (used at `used_at`, named `name`).
    pub fn new(
        el: &'a Element,
        used_at: &'a Element,
        name: Option<&'a str>,
        ids: &Ids<'a>,
        depth: usize,
    ) -> Result<Self, MitsubaError> {
        if depth > 32 {
            return Err(used_at.error("references nest too deep (a cycle of <ref>s?)"));
        }
        let mut props = Vec::new();
        let mut objects = Vec::new();
        for c in &el.children {
            if PROPERTY_TAGS.contains(&c.tag.as_str()) {
                c.required("name")?;
                if let Some(other) = props
                    .iter()
                    .find(|p: &&&Element| p.attr("name") == c.attr("name"))
                {
                    return Err(c.error(format!(
                        "parameter \"{}\" is given twice (first at line {})",
                        c.attr("name").unwrap_or(""),
                        other.at.line
                    )));
                }
                props.push(c);
            } else if c.tag == "ref" {
                let target = ids.get(c)?;
                let name = c.attr("name").or(target.attr("name"));
                objects.push(Plugin::new(target, c, name, ids, depth + 1)?);
            } else {
                objects.push(Plugin::new(c, c, c.attr("name"), ids, depth + 1)?);
            }
        }
        Ok(Self {
            el,
            name,
            used_at,
            props,
            objects,
            asked: RefCell::new(Vec::new()),
            files: ids.doc,
        })
    }

    /// The object's class (its tag: `bsdf`, `shape`, ...).
    pub fn class(&self) -> &str {
        &self.el.tag
    }

    /// The plugin type (`type` attribute).
    pub fn kind(&self) -> Result<&'a str, MitsubaError> {
        self.el.required("type")
    }

    /// An error at this plugin's element.
    pub fn error(&self, message: impl Into<String>) -> MitsubaError {
        self.el.error(message)
    }

    fn ask(&self, name: &str) -> Option<&'a Element> {
        let mut asked = self.asked.borrow_mut();
        if !asked.iter().any(|a| a == name) {
            asked.push(name.to_owned());
        }
        self.props
            .iter()
            .copied()
            .find(|p| p.attr("name") == Some(name))
    }

    fn wrong_type(&self, p: &Element, want: &str) -> MitsubaError {
        p.error(format!(
            "parameter of {} should be {want}",
            self.el.describe()
        ))
    }

    /// `<float>` (or `<integer>`) `name`.
    pub fn float(&self, name: &str) -> Result<Option<f64>, MitsubaError> {
        let Some(p) = self.ask(name) else {
            return Ok(None);
        };
        match p.tag.as_str() {
            "float" | "integer" => number(p).map(Some),
            _ => Err(self.wrong_type(p, "a <float>")),
        }
    }

    /// `<float>` `name`, or `default`.
    pub fn float_or(&self, name: &str, default: f64) -> Result<f64, MitsubaError> {
        Ok(self.float(name)?.unwrap_or(default))
    }

    /// `<integer>` `name`.
    pub fn integer(&self, name: &str) -> Result<Option<i64>, MitsubaError> {
        let Some(p) = self.ask(name) else {
            return Ok(None);
        };
        if p.tag != "integer" {
            return Err(self.wrong_type(p, "an <integer>"));
        }
        let v = p.required("value")?;
        v.trim()
            .parse()
            .map(Some)
            .map_err(|_| p.error(format!("value=\"{v}\" is not an integer")))
    }

    /// `<boolean>` `name`.
    pub fn boolean(&self, name: &str) -> Result<Option<bool>, MitsubaError> {
        let Some(p) = self.ask(name) else {
            return Ok(None);
        };
        if p.tag != "boolean" {
            return Err(self.wrong_type(p, "a <boolean>"));
        }
        match p.required("value")?.trim() {
            "true" => Ok(Some(true)),
            "false" => Ok(Some(false)),
            v => Err(p.error(format!("value=\"{v}\" is not true or false"))),
        }
    }

    /// `<string>` `name`.
    pub fn string(&self, name: &str) -> Result<Option<&'a str>, MitsubaError> {
        let Some(p) = self.ask(name) else {
            return Ok(None);
        };
        if p.tag != "string" {
            return Err(self.wrong_type(p, "a <string>"));
        }
        p.required("value").map(Some)
    }

    /// The file of `<string name>`, found as Mitsuba's resolver does.
    pub fn file(&self, name: &str) -> Result<Option<PathBuf>, MitsubaError> {
        let Some(s) = self.string(name)? else {
            return Ok(None);
        };
        let p = self.ask(name).expect("asked above");
        Ok(Some(self.files.resolve(&p.dir, s)))
    }

    /// `<point>` or `<vector>` `name`.
    pub fn vector(&self, name: &str) -> Result<Option<DVec3>, MitsubaError> {
        let Some(p) = self.ask(name) else {
            return Ok(None);
        };
        if !matches!(p.tag.as_str(), "point" | "vector") {
            return Err(self.wrong_type(p, "a <point> or <vector>"));
        }
        transform::xyz(p, None).map(Some)
    }

    /// `<transform>` `name`: the matrix of its operations.
    pub fn transform(&self, name: &str) -> Result<Option<DMat4>, MitsubaError> {
        let Some(p) = self.ask(name) else {
            return Ok(None);
        };
        if p.tag != "transform" {
            return Err(self.wrong_type(p, "a <transform>"));
        }
        transform::parse(p).map(Some)
    }

    /// The element of property `name` (for messages), when given.
    pub fn prop_element(&self, name: &str) -> Option<&'a Element> {
        self.props
            .iter()
            .copied()
            .find(|p| p.attr("name") == Some(name))
    }

    /// A colour `name`: `<rgb>`, `<spectrum>`, `<float>` or a nested `<texture>`;
    /// `emitter` says whether it is a radiance (a wavelength list is not clamped).
    pub fn colour(&self, name: &str, emitter: bool) -> Result<Option<Colour<'_>>, MitsubaError> {
        if let Some(p) = self.ask(name) {
            return match p.tag.as_str() {
                "rgb" => spectrum::rgb(p).map(|c| Some(Colour::Rgb(c))),
                "spectrum" => spectrum::spectrum(p, emitter).map(|c| Some(Colour::Rgb(c))),
                "float" | "integer" => number(p).map(|v| Some(Colour::Rgb([v as f32; 3]))),
                _ => Err(self.wrong_type(p, "an <rgb>, <spectrum>, <float> or <texture>")),
            };
        }
        Ok(self.object_named(name).map(Colour::Texture))
    }

    /// A colour `name` that must be constant (no texture), or `default`.
    pub fn rgb_or(
        &self,
        name: &str,
        default: [f32; 3],
        emitter: bool,
    ) -> Result<[f32; 3], MitsubaError> {
        match self.colour(name, emitter)? {
            None => Ok(default),
            Some(Colour::Rgb(c)) => Ok(c),
            Some(Colour::Texture(t)) => Err(t.used_at.error(format!(
                "a texture for \"{name}\" of {} is not supported yet: give an <rgb> or <float>",
                self.el.describe()
            ))),
        }
    }

    /// The nested objects of class `class` (`bsdf`, `emitter`, ...).
    pub fn objects(&self, class: &str) -> impl Iterator<Item = &Plugin<'a>> {
        let class = class.to_owned();
        self.ask(&format!("<{class}>"));
        self.objects.iter().filter(move |o| o.el.tag == class)
    }

    /// The nested object named `name` (`<medium name="interior">`).
    pub fn object_named(&self, name: &str) -> Option<&Plugin<'a>> {
        self.ask(name);
        self.objects.iter().find(|o| o.name == Some(name))
    }

    /// The one nested object of class `class`, if any; two are an error.
    pub fn object(&self, class: &str) -> Result<Option<&Plugin<'a>>, MitsubaError> {
        let mut it = self.objects(class);
        let first = it.next();
        if let Some(second) = it.next() {
            return Err(second
                .used_at
                .error(format!("{} takes one <{class}>", self.el.describe())));
        }
        Ok(first)
    }

    /// Errors on the first parameter or nested object that was not asked for.
    pub fn finish(&self) -> Result<(), MitsubaError> {
        let asked = self.asked.borrow();
        let supported = || {
            let names: Vec<&str> = asked.iter().map(String::as_str).collect();
            if names.is_empty() {
                "none".to_owned()
            } else {
                names.join(", ")
            }
        };
        for p in &self.props {
            let name = p.attr("name").unwrap_or_default();
            if !asked.iter().any(|a| a == name) {
                return Err(p.error(format!(
                    "{} has no parameter \"{name}\" in voltrace (supported: {})",
                    self.el.describe(),
                    supported()
                )));
            }
        }
        for o in &self.objects {
            let by_class = asked.iter().any(|a| *a == format!("<{}>", o.el.tag));
            let by_name = o.name.is_some_and(|n| asked.iter().any(|a| a == n));
            if !(by_class || by_name) {
                return Err(o.used_at.error(format!(
                    "{} cannot hold this in voltrace (supported: {})",
                    self.el.describe(),
                    supported()
                )));
            }
        }
        Ok(())
    }
}

/// The number in `value` of a `<float>` or `<integer>`.
pub fn number(p: &Element) -> Result<f64, MitsubaError> {
    let v = p.required("value")?;
    v.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| p.error(format!("value=\"{v}\" is not a finite number")))
}
