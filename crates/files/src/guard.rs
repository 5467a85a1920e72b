//! No command writes over its inputs (issue 24, deliverable 3): an output path is
//! compared with the command's input files and input directories before anything is
//! written, after symlinks (both paths resolved) and hard links (the same device and
//! inode), and refused when it would replace an input or write into an input directory.
//!
//! A file output is refused when it, or the `<output>.partial` it is written under
//! first, resolves to an input file or to a file of an input directory, or lies inside
//! an input directory. An output directory (a run directory, a directory of tables) is
//! refused when it is an input, lies inside an input directory, or contains an input.

use std::fmt;
use std::os::unix::fs::MetadataExt;
use std::path::{Component, Path, PathBuf};

/// Why an output path was refused; the message names both paths.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OverwriteError {
    /// The output is one of the inputs (the same path after symlinks, or the same file).
    IsInput {
        /// The output path as given.
        output: PathBuf,
        /// The input it would replace, as given.
        input: PathBuf,
    },
    /// The output lies inside an input directory (a run directory the command reads).
    InsideInputDir {
        /// The output path as given.
        output: PathBuf,
        /// The input directory, as given.
        dir: PathBuf,
    },
    /// An output directory holds one of the inputs.
    ContainsInput {
        /// The output directory as given.
        output: PathBuf,
        /// The input inside it, as given.
        input: PathBuf,
    },
}

impl fmt::Display for OverwriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OverwriteError::IsInput { output, input } => write!(
                f,
                "refusing to write {}: it is the input {}; give an output path that is not \
                 one of the command's inputs",
                output.display(),
                input.display()
            ),
            OverwriteError::InsideInputDir { output, dir } => write!(
                f,
                "refusing to write {}: it lies inside the input directory {}, which the \
                 command must leave as it is; give an output outside it",
                output.display(),
                dir.display()
            ),
            OverwriteError::ContainsInput { output, input } => write!(
                f,
                "refusing to write into {}: it contains the input {}; give an output \
                 directory that holds none of the command's inputs",
                output.display(),
                input.display()
            ),
        }
    }
}

impl std::error::Error for OverwriteError {}

/// `path` made absolute and resolved up to its parent ([`resolve_all`]), with its last
/// component as it is, not followed: where a file of that name would be written.
fn resolve_parent(path: &Path) -> PathBuf {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(path)
    };
    let Some(name) = abs.file_name().map(|n| n.to_os_string()) else {
        return resolve_all(&abs);
    };
    let mut out = resolve_all(abs.parent().unwrap_or(Path::new("/")));
    out.push(name);
    out
}

/// `path` made absolute and resolved through every symlink that exists on it, the last
/// component too: each existing prefix canonicalized in turn (so a `..` after it is its
/// real parent), the part that does not exist yet appended lexically.
fn resolve_all(path: &Path) -> PathBuf {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(path)
    };
    let mut out = PathBuf::from("/");
    for c in abs.components() {
        match c {
            Component::Prefix(_) | Component::RootDir | Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            Component::Normal(name) => {
                out.push(name);
                if let Ok(real) = out.canonicalize() {
                    out = real;
                }
            }
        }
    }
    out
}

/// The (device, inode) of what `path` names, following symlinks, when it exists.
fn identity(path: &Path) -> Option<(u64, u64)> {
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

/// The (device, inode) of `path` itself, not following a last symlink.
fn link_identity(path: &Path) -> Option<(u64, u64)> {
    std::fs::symlink_metadata(path)
        .ok()
        .map(|m| (m.dev(), m.ino()))
}

/// Every name a path may be known by: as resolved up to its parent, and fully resolved.
fn names(path: &Path) -> [PathBuf; 2] {
    [resolve_parent(path), resolve_all(path)]
}

/// The (device, inode) of every file under `dir` (depth at most 4, at most 100,000
/// entries: a run directory holds a few files and its replays'), to catch an output
/// that is a hard link to one of them.
fn identities_under(dir: &Path) -> Vec<(u64, u64)> {
    const MAX_DEPTH: usize = 4;
    const MAX_ENTRIES: usize = 100_000;
    let mut found = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), 0)];
    let mut seen = 0;
    while let Some((d, depth)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            seen += 1;
            if seen > MAX_ENTRIES {
                return found;
            }
            let Ok(meta) = entry.metadata() else { continue };
            if meta.is_dir() {
                if depth < MAX_DEPTH {
                    stack.push((entry.path(), depth + 1));
                }
            } else {
                found.push((meta.dev(), meta.ino()));
            }
        }
    }
    found
}

/// Whether `inner` is `outer` or lies inside it, both resolved.
fn within(inner: &Path, outer: &Path) -> bool {
    inner.starts_with(outer)
}

/// Whether the resolved path `p` or one of its existing ancestors is the directory of
/// identity `dir` (the same directory reached another way, e.g. a bind mount).
fn has_ancestor_identity(p: &Path, dir: (u64, u64)) -> bool {
    p.ancestors().any(|a| identity(a) == Some(dir))
}

/// Refuse a file output that would replace one of `inputs` or write into one of
/// `input_dirs`: `output` (or its `.partial`) resolves, after symlinks, to an input
/// file; it is the same file as an input or as a file under an input directory (a hard
/// link); or it lies inside an input directory. The error names both paths.
pub fn refuse_output_over_inputs(
    output: &Path,
    inputs: &[&Path],
    input_dirs: &[&Path],
) -> Result<(), OverwriteError> {
    let partial = crate::partial_path(output);
    for out in [output, partial.as_path()] {
        let out_names = names(out);
        let out_ids = [identity(out), link_identity(out)];
        for &input in inputs {
            let in_names = names(input);
            let same_name = out_names.iter().any(|o| in_names.contains(o));
            let in_id = identity(input);
            let same_file = in_id.is_some() && out_ids.contains(&in_id);
            if same_name || same_file {
                return Err(OverwriteError::IsInput {
                    output: output.to_path_buf(),
                    input: input.to_path_buf(),
                });
            }
        }
        for &dir in input_dirs {
            let dir_resolved = resolve_all(dir);
            let inside = out_names.iter().any(|o| within(o, &dir_resolved))
                || identity(dir).is_some_and(|id| {
                    out_names
                        .iter()
                        .any(|o| o.parent().is_some_and(|p| has_ancestor_identity(p, id)))
                });
            let linked = out_ids.iter().any(Option::is_some) && {
                let under = identities_under(dir);
                out_ids.iter().flatten().any(|id| under.contains(id))
            };
            if inside || linked {
                return Err(OverwriteError::InsideInputDir {
                    output: output.to_path_buf(),
                    dir: dir.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

/// Refuse an output directory that is an input, lies inside an input directory
/// (or is one), or contains one of `inputs` or `input_dirs`. The error names both paths.
pub fn refuse_output_dir_over_inputs(
    output_dir: &Path,
    inputs: &[&Path],
    input_dirs: &[&Path],
) -> Result<(), OverwriteError> {
    let out = resolve_all(output_dir);
    let out_id = identity(output_dir);
    for &input in inputs.iter().chain(input_dirs) {
        let resolved = names(input);
        if resolved.contains(&out) || (out_id.is_some() && identity(input) == out_id) {
            return Err(OverwriteError::IsInput {
                output: output_dir.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
        let contained = resolved.iter().any(|r| within(r, &out))
            || out_id.is_some_and(|id| {
                resolved
                    .iter()
                    .any(|r| r.parent().is_some_and(|p| has_ancestor_identity(p, id)))
            });
        if contained {
            return Err(OverwriteError::ContainsInput {
                output: output_dir.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    for &dir in input_dirs {
        let dir_resolved = resolve_all(dir);
        let inside = within(&out, &dir_resolved)
            || identity(dir).is_some_and(|id| has_ancestor_identity(&out, id));
        if inside {
            return Err(OverwriteError::InsideInputDir {
                output: output_dir.to_path_buf(),
                dir: dir.to_path_buf(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarmshow-guard-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d.canonicalize().unwrap()
    }

    #[test]
    fn an_output_at_an_inputs_path_is_refused_naming_both() {
        let d = dir("same");
        let input = d.join("w.zip");
        std::fs::write(&input, b"zip").unwrap();
        let e = refuse_output_over_inputs(&input, &[&input], &[]).unwrap_err();
        assert_eq!(
            e,
            OverwriteError::IsInput {
                output: input.clone(),
                input: input.clone()
            }
        );
        let text = e.to_string();
        assert!(text.contains("refusing to write") && text.contains("it is the input"));
        // The same file spelled another way: `./`, `..`.
        let other = d.join(".").join("sub").join("..").join("w.zip");
        assert!(refuse_output_over_inputs(&other, &[&input], &[]).is_err());
        // Another name is fine.
        assert!(refuse_output_over_inputs(&d.join("x.zip"), &[&input], &[]).is_ok());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_symlink_alias_of_an_input_is_refused() {
        let d = dir("symlink");
        let input = d.join("b.toml");
        std::fs::write(&input, b"x").unwrap();
        // A link to the input file, and a directory link through which it is reached.
        let link = d.join("link.toml");
        std::os::unix::fs::symlink(&input, &link).unwrap();
        std::os::unix::fs::symlink(&d, d.join("again")).unwrap();
        assert!(refuse_output_over_inputs(&link, &[&input], &[]).is_err());
        assert!(refuse_output_over_inputs(&d.join("again/b.toml"), &[&input], &[]).is_err());
        // The input given through the link, the output by its real name.
        assert!(refuse_output_over_inputs(&input, &[&link], &[]).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_hard_link_of_an_input_or_of_a_file_of_an_input_directory_is_refused() {
        let d = dir("hardlink");
        let input = d.join("b.toml");
        std::fs::write(&input, b"x").unwrap();
        let alias = d.join("alias.toml");
        std::fs::hard_link(&input, &alias).unwrap();
        assert!(matches!(
            refuse_output_over_inputs(&alias, &[&input], &[]),
            Err(OverwriteError::IsInput { .. })
        ));
        let run = d.join("run");
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(run.join("log.bin"), b"log").unwrap();
        let out = d.join("elsewhere.bin");
        std::fs::hard_link(run.join("log.bin"), &out).unwrap();
        assert!(matches!(
            refuse_output_over_inputs(&out, &[], &[&run]),
            Err(OverwriteError::InsideInputDir { .. })
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_output_inside_an_input_directory_is_refused_even_through_a_symlink() {
        let d = dir("inside");
        let run = d.join("run");
        std::fs::create_dir_all(&run).unwrap();
        std::os::unix::fs::symlink(&run, d.join("alias")).unwrap();
        for out in [
            run.join("summary.json"),
            run.join("replay/log.bin"),
            d.join("alias/new.json"),
        ] {
            let e = refuse_output_over_inputs(&out, &[], &[&run]).unwrap_err();
            assert!(
                e.to_string().contains("lies inside the input directory"),
                "{}: {e}",
                out.display()
            );
        }
        assert!(refuse_output_over_inputs(&d.join("run-replay/x"), &[], &[&run]).is_ok());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_output_directory_at_in_or_around_an_input_is_refused() {
        let d = dir("outdir");
        let run = d.join("run");
        std::fs::create_dir_all(&run).unwrap();
        let scenario = d.join("s.toml");
        std::fs::write(&scenario, b"x").unwrap();
        // The run itself, a directory inside it, a directory around it.
        assert!(matches!(
            refuse_output_dir_over_inputs(&run, &[], &[&run]),
            Err(OverwriteError::IsInput { .. })
        ));
        assert!(matches!(
            refuse_output_dir_over_inputs(&run.join("replay"), &[], &[&run]),
            Err(OverwriteError::InsideInputDir { .. })
        ));
        assert!(matches!(
            refuse_output_dir_over_inputs(&d, &[], &[&run]),
            Err(OverwriteError::ContainsInput { .. })
        ));
        // A directory holding the scenario it is written from.
        let e = refuse_output_dir_over_inputs(&d, &[&scenario], &[]).unwrap_err();
        assert!(e.to_string().contains("it contains the input"), "{e}");
        // A sibling is fine.
        assert!(refuse_output_dir_over_inputs(&d.join("out"), &[&scenario], &[&run]).is_ok());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_partial_name_an_output_is_written_under_is_checked_too() {
        let d = dir("partial");
        let input = d.join("a.zip.partial");
        std::fs::write(&input, b"x").unwrap();
        assert!(refuse_output_over_inputs(&d.join("a.zip"), &[&input], &[]).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
