//! The module graph of src/, read from the source: no import cycle between files, and every
//! import runs down the layers below (a file may use its own top-level module and lower layers).
//! An item is traced through `pub use` re-exports to the file that defines it; the re-exports
//! themselves are facades and count only for the layers.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use syn::visit::Visit;

use crate::common::root;

/// The layers, lowest first; a module may import only from its own and from lower layers, and
/// never from another module of its own layer.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["core"],
    &["manoeuvre"],
    &["scenario"],
    &["onboard", "world"],
    &["record"],
    &["assemble"],
    &["transport"],
    &["runner", "dashboard"],
    &["envelope", "sweep"],
    &["design"],
    &["cli"],
];

struct Module {
    file: String,
    /// mod.rs or lib.rs: `self` is the module itself.
    defs: BTreeSet<String>,
    /// `pub use`: the name bound and the absolute path it names.
    reexports: BTreeMap<String, Vec<String>>,
    /// Absolute paths of `use` items and inline `crate::`/`super::` paths.
    imports: Vec<Vec<String>>,
    /// Absolute paths of `pub use` items.
    facades: Vec<Vec<String>>,
}

fn is_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg")
            && a.parse_args::<syn::Meta>()
                .is_ok_and(|m| m.path().is_ident("test"))
    })
}

/// Every path a use tree names, with the name it binds.
fn flatten(tree: &syn::UseTree, prefix: &mut Vec<String>, out: &mut Vec<(Vec<String>, String)>) {
    match tree {
        syn::UseTree::Path(p) => {
            prefix.push(p.ident.to_string());
            flatten(&p.tree, prefix, out);
            prefix.pop();
        }
        syn::UseTree::Name(n) if n.ident == "self" => {
            out.push((prefix.clone(), prefix.last().cloned().unwrap_or_default()))
        }
        syn::UseTree::Name(n) => {
            let mut p = prefix.clone();
            p.push(n.ident.to_string());
            out.push((p, n.ident.to_string()));
        }
        syn::UseTree::Rename(r) => {
            let mut p = prefix.clone();
            p.push(r.ident.to_string());
            out.push((p, r.rename.to_string()));
        }
        syn::UseTree::Glob(_) => out.push((prefix.clone(), "*".into())),
        syn::UseTree::Group(g) => g.items.iter().for_each(|t| flatten(t, prefix, out)),
    }
}

/// `crate::`, `super::` and `self::` paths as absolute module paths (a crate's own under the
/// module path `krate` its root stands for); a first segment naming a child module of `me` is
/// relative to it; anything else is another crate (None).
fn absolute(
    krate: &[String],
    me: &[String],
    path: &[String],
    children: &BTreeSet<Vec<String>>,
) -> Option<Vec<String>> {
    let (first, rest) = path.split_first()?;
    match first.as_str() {
        "crate" => Some([krate, rest].concat()),
        "self" => Some([me, rest].concat()),
        "super" => {
            let mut base = me.to_vec();
            let mut rest = path;
            while rest.first().is_some_and(|s| s == "super") {
                base.pop();
                rest = &rest[1..];
            }
            Some([base.as_slice(), rest].concat())
        }
        _ => {
            let child = [me, &path[..1]].concat();
            children.contains(&child).then(|| [me, path].concat())
        }
    }
}

struct InlinePaths(Vec<Vec<String>>);

impl<'ast> Visit<'ast> for InlinePaths {
    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segs: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        if segs.len() > 1 && matches!(segs[0].as_str(), "crate" | "super") {
            self.0.push(segs);
        }
        syn::visit::visit_path(self, p);
    }
    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if !is_test(&m.attrs) {
            syn::visit::visit_item_mod(self, m);
        }
    }
    fn visit_item_use(&mut self, _: &'ast syn::ItemUse) {}
}

fn module_path(krate: &[String], src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = krate
        .iter()
        .cloned()
        .chain(rel.iter().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) && parts.len() > krate.len()
    {
        parts.pop();
    }
    parts
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The modules of the platoon crate (src/) and of the core crate it names `core` (src/core/,
/// whose root is its mod.rs): one graph, in which the core is the module `core`.
fn read_modules() -> BTreeMap<Vec<String>, Module> {
    let src = root().join("src");
    let core = src.join("core");
    let mut modules = read_crate(&[], &src, &[src.join("main.rs")], &core);
    modules.extend(read_crate(
        &["core".to_string()],
        &core,
        &[],
        &src.join("none"),
    ));
    modules
}

/// The modules of the crate whose root folder is `src`, as module paths under `krate`, without
/// the files `skip` and the folder `other` (another crate).
fn read_crate(
    krate: &[String],
    src: &Path,
    skip: &[std::path::PathBuf],
    other: &Path,
) -> BTreeMap<Vec<String>, Module> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files.retain(|f| !skip.contains(f) && !f.starts_with(other));
    let paths: BTreeSet<Vec<String>> = files.iter().map(|f| module_path(krate, src, f)).collect();
    let mut modules = BTreeMap::new();
    for f in &files {
        let me = module_path(krate, src, f);
        let text = std::fs::read_to_string(f).unwrap();
        let ast = syn::parse_file(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let mut m = Module {
            file: f.strip_prefix(root()).unwrap().display().to_string(),
            defs: BTreeSet::new(),
            reexports: BTreeMap::new(),
            imports: Vec::new(),
            facades: Vec::new(),
        };
        let mut inline = InlinePaths(Vec::new());
        for item in &ast.items {
            let ident = match item {
                syn::Item::Struct(i) => Some(&i.ident),
                syn::Item::Enum(i) => Some(&i.ident),
                syn::Item::Fn(i) => Some(&i.sig.ident),
                syn::Item::Trait(i) => Some(&i.ident),
                syn::Item::Type(i) => Some(&i.ident),
                syn::Item::Const(i) => Some(&i.ident),
                syn::Item::Static(i) => Some(&i.ident),
                syn::Item::Union(i) => Some(&i.ident),
                syn::Item::Macro(i) => i.ident.as_ref(),
                _ => None,
            };
            if let Some(i) = ident {
                m.defs.insert(i.to_string());
            }
            if let syn::Item::Mod(md) = item {
                if is_test(&md.attrs) {
                    continue;
                }
            }
            if let syn::Item::Use(u) = item {
                if is_test(&u.attrs) {
                    continue;
                }
                let mut named = Vec::new();
                flatten(&u.tree, &mut Vec::new(), &mut named);
                let public = !matches!(u.vis, syn::Visibility::Inherited);
                for (path, name) in named {
                    let Some(abs) = absolute(krate, &me, &path, &paths) else {
                        continue;
                    };
                    if public {
                        m.reexports.insert(name, abs.clone());
                        m.facades.push(abs);
                    } else {
                        m.imports.push(abs);
                    }
                }
                continue;
            }
            inline.visit_item(item);
        }
        m.imports.extend(
            inline
                .0
                .iter()
                .filter_map(|p| absolute(krate, &me, p, &paths)),
        );
        modules.insert(me, m);
    }
    modules
}

/// The file that defines what `path` names (or the module it names).
fn resolve(
    modules: &BTreeMap<Vec<String>, Module>,
    path: &[String],
    depth: u32,
) -> Option<Vec<String>> {
    (0..=path.len()).rev().find_map(|n| {
        let m = modules.get(&path[..n])?;
        if let Some(item) = path.get(n).filter(|x| *x != "*" && depth < 20) {
            if !m.defs.contains(item) {
                if let Some(target) = m.reexports.get(item) {
                    let further = [target.as_slice(), &path[n + 1..]].concat();
                    return resolve(modules, &further, depth + 1);
                }
            }
        }
        Some(path[..n].to_vec())
    })
}

fn layer(top: &str) -> usize {
    LAYERS
        .iter()
        .position(|l| l.contains(&top))
        .unwrap_or_else(|| panic!("src/{top} is in no layer of tests/it/modules.rs: add it"))
}

#[test]
fn no_import_runs_upward_or_sideways() {
    let modules = read_modules();
    let mut wrong = BTreeSet::new();
    for (me, m) in &modules {
        let Some(top) = me.first() else { continue };
        for path in m.imports.iter().chain(&m.facades) {
            let Some(to) = resolve(&modules, path, 0) else {
                continue;
            };
            let Some(their) = to.first() else { continue };
            if their != top && layer(their) >= layer(top) {
                wrong.insert(format!("{} uses crate::{}", m.file, to.join("::")));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the layers {LAYERS:?}:\n{}",
        wrong.into_iter().collect::<Vec<_>>().join("\n")
    );
}

#[test]
fn no_two_files_import_each_other_even_through_others() {
    let modules = read_modules();
    let edges: BTreeMap<&Vec<String>, BTreeSet<Vec<String>>> = modules
        .iter()
        .map(|(me, m)| {
            let to = m.imports.iter().filter_map(|p| resolve(&modules, p, 0));
            (me, to.filter(|t| t != me).collect())
        })
        .collect();
    // Kosaraju: a strongly connected set of two or more files is a cycle.
    let mut order = Vec::new();
    let mut seen = BTreeSet::new();
    fn forward<'a>(
        v: &'a Vec<String>,
        e: &'a BTreeMap<&Vec<String>, BTreeSet<Vec<String>>>,
        seen: &mut BTreeSet<&'a Vec<String>>,
        order: &mut Vec<&'a Vec<String>>,
    ) {
        if !seen.insert(v) {
            return;
        }
        for w in &e[v] {
            if let Some((k, _)) = e.get_key_value(w) {
                forward(k, e, seen, order);
            }
        }
        order.push(v);
    }
    for v in edges.keys() {
        forward(v, &edges, &mut seen, &mut order);
    }
    let mut cycles = Vec::new();
    let mut placed: BTreeSet<&Vec<String>> = BTreeSet::new();
    for v in order.into_iter().rev() {
        if placed.contains(v) {
            continue;
        }
        let mut set = vec![v];
        placed.insert(v);
        let mut i = 0;
        while i < set.len() {
            let w = set[i];
            for (u, to) in &edges {
                if to.contains(w) && placed.insert(u) {
                    set.push(u);
                }
            }
            i += 1;
        }
        if set.len() > 1 {
            let names: Vec<String> = set.iter().map(|m| modules[*m].file.clone()).collect();
            cycles.push(names.join(" <-> "));
        }
    }
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
}

#[test]
fn the_check_sees_a_cycle_and_an_upward_import() {
    // The reader must see what it checks: scenario uses core, assemble uses scenario and onboard.
    let modules = read_modules();
    let uses = |from: &[&str], to: &str| {
        let from: Vec<String> = from.iter().map(|s| s.to_string()).collect();
        modules[&from]
            .imports
            .iter()
            .filter_map(|p| resolve(&modules, p, 0))
            .any(|t| t.first().is_some_and(|t| t == to))
    };
    assert!(uses(&["scenario", "load"], "core"));
    assert!(uses(&["assemble"], "onboard") && uses(&["assemble"], "scenario"));
    assert!(layer("cli") > layer("scenario") && layer("onboard") == layer("world"));
}

/// The pure core is a crate of its own whose dependencies are the maths and serde: it builds,
/// and runs on a vehicle's computer, without Python, Zenoh or any I/O crate.
#[test]
fn the_core_crate_depends_on_nothing_but_maths_and_serde() {
    let text = std::fs::read_to_string(root().join("src/core/Cargo.toml")).unwrap();
    let manifest: toml::Table = toml::from_str(&text).unwrap();
    let deps: Vec<&String> = manifest["dependencies"]
        .as_table()
        .unwrap()
        .keys()
        .collect();
    assert!(!deps.is_empty());
    for d in &deps {
        assert!(
            ["nalgebra", "serde"].contains(&d.as_str()),
            "src/core/Cargo.toml depends on {d}"
        );
    }
    let main: toml::Table =
        toml::from_str(&std::fs::read_to_string(root().join("Cargo.toml")).unwrap()).unwrap();
    assert!(main["dependencies"].get("platoon-core").is_some());
}
