//! How a path written in a graph becomes the file a node reads (issue 21).
//!
//! **Architecture Invariant:** a path a node reads is resolved exactly once, by [`resolve`],
//! against the graph's folder made absolute when the graph is loaded ([`graph_dir`]), or
//! against the folder of the file that names it (a scene file's meshes). How a file then
//! enters a cache key (its content) is the engine's business: `specgraph_core::files`.

use std::path::{Path, PathBuf};

mod bounded;

pub(crate) use bounded::what_it_is;
pub use bounded::{open_limited, read_limited, read_text_limited, LimitedFile, ReadError};

/// The absolute folder of the graph file at `graph_path` (its parent, made absolute against
/// the working directory once, at load time). A label such as `<stdin>` has the working
/// directory as its folder. Symlinks are kept as written: the file a path names is the same
/// either way, and its content is what the key sees.
pub fn graph_dir(graph_path: &Path) -> PathBuf {
    let parent = match graph_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    absolute(parent)
}

/// `p` made absolute against the working directory, lexically (`.` components dropped);
/// unchanged if that fails (no working directory), so messages still name something.
pub fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// The one join of the project: `base/p`, or `p` itself when absolute. `base` is a graph's
/// folder from [`graph_dir`] (or a scene file's folder), so the result is absolute.
pub fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_way_of_naming_a_graph_gives_one_absolute_folder() {
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(graph_dir(Path::new("x.ron")), cwd);
        assert_eq!(graph_dir(Path::new("graphs/x.ron")), cwd.join("graphs"));
        assert_eq!(graph_dir(Path::new("./graphs/x.ron")), cwd.join("graphs"));
        assert_eq!(graph_dir(Path::new("/a/b/x.ron")), PathBuf::from("/a/b"));
        assert_eq!(graph_dir(Path::new("<stdin>")), cwd);
        // Resolving an already resolved path is the identity: no second join can happen.
        let once = resolve(
            &graph_dir(Path::new("graphs/x.ron")),
            Path::new("scene/a.obj"),
        );
        assert!(once.is_absolute());
        assert_eq!(resolve(&cwd.join("graphs"), &once), once);
    }
}
