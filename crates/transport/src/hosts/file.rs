//! The hosts file, `hosts.toml`: one `[[host]]` table per machine, validated on load.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{HostsError, MAX_FILE_BYTES, MAX_HOSTS, MAX_NAME_CHARS, Result};
use swarmshow_core::msg::MAX_DRONES;
use swarmshow_files::InputProblem;

/// The hosts file: the machines a multi-host run spans, host 0 first.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostsFile {
    /// The hosts, in the order of the file's `[[host]]` tables; host 0 runs the plant.
    #[serde(rename = "host", default)]
    pub hosts: Vec<HostSpec>,
}

/// One machine of a multi-host run: a `[[host]]` table.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostSpec {
    /// Unique name, 1..=[`MAX_NAME_CHARS`] characters of `A-Z a-z 0-9 -` ("a").
    pub name: String,
    /// Endpoint the host listens on, `tcp/<address>:<port>` with port 1..=65535
    /// ("tcp/127.0.0.1:17447"). Required on host 0, which every other host connects to;
    /// allowed but unused on the others.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub listen: Option<String>,
    /// How many drones this host flies (8). Given on every host or on none; when given,
    /// they must sum to N ([`super::Placement::for_hosts`]); when not, N is split evenly.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drones: Option<usize>,
    /// Absolute root directory of this host's iceoryx2 domain ("/tmp/iceoryx2-b/");
    /// `None` keeps iceoryx2's default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iox_root: Option<PathBuf>,
}

impl HostsFile {
    /// Read, parse and validate a hosts file; refuses files over [`MAX_FILE_BYTES`].
    pub fn load(path: &Path) -> Result<HostsFile> {
        let shown = path.display().to_string();
        let io = |reason| HostsError::Io {
            path: shown.clone(),
            reason,
        };
        // Only a regular file, at most MAX_FILE_BYTES, counted while it is read.
        let limit = swarmshow_files::InputLimit::new(MAX_FILE_BYTES, "a hosts file");
        let text =
            swarmshow_files::read_input_to_string(path, limit).map_err(|e| match e.problem() {
                InputProblem::TooLarge(_) => HostsError::TooLarge {
                    path: shown.clone(),
                    limit: MAX_FILE_BYTES,
                },
                _ if e.is_refused() => HostsError::Parse {
                    path: shown.clone(),
                    message: e.reason(),
                },
                _ => io(e.into_io_error()),
            })?;
        Self::from_toml(&text, &shown)
    }

    /// Parse and validate a hosts file from TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<HostsFile> {
        let file: HostsFile = toml::from_str(text).map_err(|e| HostsError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        file.validate_as(origin)?;
        Ok(file)
    }

    /// Check every host (errors name the origin "hosts file"): 1..=[`MAX_HOSTS`] hosts,
    /// names valid and unique, `listen` on host 0, every `listen` a
    /// `tcp/<address>:<port>` endpoint, `drones` at most [`MAX_DRONES`], every `iox_root`
    /// absolute and UTF-8.
    pub fn validate(&self) -> Result<()> {
        self.validate_as("hosts file")
    }

    /// [`HostsFile::validate`] with errors naming `origin`.
    fn validate_as(&self, origin: &str) -> Result<()> {
        let count = self.hosts.len();
        if count == 0 || count > MAX_HOSTS {
            return Err(HostsError::HostCount {
                path: origin.to_string(),
                count,
            });
        }
        let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
        for (index, host) in self.hosts.iter().enumerate() {
            let fail =
                |field: &'static str, value: Option<String>, message: String| HostsError::Host {
                    path: origin.to_string(),
                    index,
                    name: host.name.clone(),
                    field,
                    value,
                    message,
                };
            let quoted = |s: &str| Some(format!("{s:?}"));
            check_name(&host.name).map_err(|m| fail("name", quoted(&host.name), m))?;
            if let Some(&first) = seen.get(host.name.as_str()) {
                return Err(fail(
                    "name",
                    quoted(&host.name),
                    format!("already the name of host {first}; names must be unique"),
                ));
            }
            seen.insert(&host.name, index);
            match &host.listen {
                Some(listen) => {
                    check_listen(listen).map_err(|m| fail("listen", quoted(listen), m))?
                }
                None if index == 0 => {
                    return Err(fail(
                        "listen",
                        None,
                        "missing; host 0 runs the plant and must listen, as \
                         tcp/<address>:<port>"
                            .to_string(),
                    ));
                }
                None => {}
            }
            if let Some(drones) = host.drones
                && drones > MAX_DRONES
            {
                return Err(fail(
                    "drones",
                    Some(drones.to_string()),
                    format!("must be 0..={MAX_DRONES}"),
                ));
            }
            if let Some(root) = &host.iox_root {
                let value = Some(format!("{:?}", root.display().to_string()));
                if root.to_str().is_none() {
                    return Err(fail("iox_root", value, "must be UTF-8".to_string()));
                }
                if !root.is_absolute() {
                    return Err(fail(
                        "iox_root",
                        value,
                        "must be an absolute path".to_string(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// A file for `n_hosts` "hosts" on this machine, talking TCP over loopback: names
    /// `h0`, `h1`, …; host 0 listens on `tcp/127.0.0.1:<port>` and keeps iceoryx2's default
    /// root; host h ≥ 1 gets its own root `/tmp/iceoryx2-h<h>/`, so the hosts share
    /// nothing in shared memory. No `drones`: N is split evenly. `n_hosts` outside
    /// 1..=[`MAX_HOSTS`] gives a file that [`HostsFile::validate`] refuses.
    pub fn loopback(n_hosts: usize, port: u16) -> HostsFile {
        let hosts = (0..n_hosts)
            .map(|h| HostSpec {
                name: format!("h{h}"),
                listen: (h == 0).then(|| format!("tcp/127.0.0.1:{port}")),
                drones: None,
                iox_root: (h > 0).then(|| PathBuf::from(format!("/tmp/iceoryx2-h{h}/"))),
            })
            .collect();
        HostsFile { hosts }
    }

    /// The file as TOML, one `[[host]]` table per host, readable by
    /// [`HostsFile::from_toml`]. Empty for a file that cannot be TOML (an `iox_root`
    /// that is not UTF-8, which [`HostsFile::validate`] refuses).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }
}

/// A host name: 1..=[`MAX_NAME_CHARS`] characters of `A-Z a-z 0-9 -`.
fn check_name(name: &str) -> std::result::Result<(), String> {
    let chars = name.chars().count();
    if (1..=MAX_NAME_CHARS).contains(&chars)
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
    {
        Ok(())
    } else {
        Err(format!(
            "must be 1..={MAX_NAME_CHARS} characters of A-Z, a-z, 0-9 and -"
        ))
    }
}

/// An endpoint `tcp/<address>:<port>`: a non-empty address without spaces or `/`, and a
/// decimal port 1..=65535 (the last `:` separates them, so `tcp/[::1]:7447` is fine).
fn check_listen(listen: &str) -> std::result::Result<(), String> {
    let form = || "must be tcp/<address>:<port>".to_string();
    let rest = listen.strip_prefix("tcp/").ok_or_else(form)?;
    let (address, port) = rest.rsplit_once(':').ok_or_else(form)?;
    if address.is_empty() || address.chars().any(|c| c.is_whitespace() || c == '/') {
        return Err(format!(
            "address {address:?}: must be non-empty, without spaces or /, in tcp/<address>:<port>"
        ));
    }
    let number = (!port.is_empty() && port.len() <= 5 && port.bytes().all(|b| b.is_ascii_digit()))
        .then(|| port.parse::<u32>().ok())
        .flatten();
    match number {
        Some(p) if (1..=65535).contains(&p) => Ok(()),
        _ => Err(format!("port {port:?}: must be a number 1..=65535")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
# Host 0 runs the plant; every other host connects to host 0's `listen` endpoint.
[[host]]
name = "a"
listen = "tcp/127.0.0.1:17447"
drones = 8
[[host]]
name = "b-2"
listen = "tcp/[::1]:7447"
drones = 8
iox_root = "/tmp/iceoryx2-b/"
"#;

    #[test]
    fn a_good_hosts_file_parses() {
        let file = HostsFile::from_toml(GOOD, "hosts.toml").unwrap();
        assert_eq!(file.hosts.len(), 2);
        assert_eq!(file.hosts[0].listen.as_deref(), Some("tcp/127.0.0.1:17447"));
        assert_eq!(file.hosts[1].drones, Some(8));
        assert_eq!(
            file.hosts[1].iox_root,
            Some(PathBuf::from("/tmp/iceoryx2-b/"))
        );
        let minimal = "[[host]]\nname = \"x\"\nlisten = \"tcp/h:1\"\n[[host]]\nname = \"y\"\n";
        assert!(HostsFile::from_toml(minimal, "m").is_ok());
    }

    /// `GOOD` with `from` replaced by `to`: the error, as text.
    fn bad(from: &str, to: &str) -> String {
        assert!(GOOD.contains(from), "{from}");
        HostsFile::from_toml(&GOOD.replace(from, to), "hosts.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn each_bad_field_is_named_with_its_host() {
        let listen = "listen = \"tcp/[::1]:7447\"";
        assert_eq!(
            bad(listen, "listen = \"udp/x:1\""),
            "hosts.toml: host 1 (\"b-2\"): listen = \"udp/x:1\": must be tcp/<address>:<port>"
        );
        for (endpoint, says) in [
            ("tcp/x", "must be tcp/<address>:<port>"),
            ("tcp/:80", "must be non-empty"),
            ("tcp/a b:80", "must be non-empty"),
            ("tcp/x:0", "port \"0\": must be a number 1..=65535"),
            ("tcp/x:65536", "must be a number 1..=65535"),
            ("tcp/x:+80", "must be a number 1..=65535"),
            ("tcp/x:", "must be a number 1..=65535"),
            ("tcp/x:99999999999999999999", "must be a number 1..=65535"),
        ] {
            let e = bad(listen, &format!("listen = {endpoint:?}"));
            assert!(
                e.starts_with("hosts.toml: host 1 (\"b-2\"): listen = "),
                "{e}"
            );
            assert!(e.contains(says), "{endpoint}: {e}");
        }
        assert_eq!(
            bad("listen = \"tcp/127.0.0.1:17447\"\n", ""),
            "hosts.toml: host 0 (\"a\"): listen: missing; host 0 runs the plant and must \
             listen, as tcp/<address>:<port>"
        );
        assert_eq!(
            bad("\"b-2\"", "\"b c\""),
            "hosts.toml: host 1 (\"b c\"): name = \"b c\": must be 1..=32 characters of A-Z, \
             a-z, 0-9 and -"
        );
        assert!(bad("\"b-2\"", "\"\"").contains("host 1 (\"\"): name = \"\": must be 1..=32"));
        assert!(bad("\"b-2\"", &format!("{:?}", "x".repeat(33))).contains("must be 1..=32"));
        assert_eq!(
            bad("\"b-2\"", "\"a\""),
            "hosts.toml: host 1 (\"a\"): name = \"a\": already the name of host 0; names \
             must be unique"
        );
        assert_eq!(
            bad("\"/tmp/iceoryx2-b/\"", "\"tmp/x\""),
            "hosts.toml: host 1 (\"b-2\"): iox_root = \"tmp/x\": must be an absolute path"
        );
        assert_eq!(
            bad("drones = 8\n[[host]]", "drones = 70000\n[[host]]"),
            "hosts.toml: host 0 (\"a\"): drones = 70000: must be 0..=65536"
        );
    }

    #[test]
    fn unknown_fields_wrong_types_and_host_counts_are_refused() {
        let e = bad("drones = 8\niox", "drones = 8\nport = 1\niox");
        assert!(
            e.starts_with("hosts.toml: ") && e.contains("unknown field `port`"),
            "{e}"
        );
        let e = HostsFile::from_toml("hostz = 1\n", "hosts.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `hostz`"), "{e}");
        let e = bad("drones = 8\n[[host]]", "drones = -1\n[[host]]");
        assert!(e.starts_with("hosts.toml: "), "{e}");
        assert_eq!(
            HostsFile::from_toml("", "hosts.toml")
                .unwrap_err()
                .to_string(),
            "hosts.toml: host: 0 [[host]] tables, must be 1..=64"
        );
        let many = HostsFile::loopback(MAX_HOSTS + 1, 1).to_toml();
        let e = HostsFile::from_toml(&many, "hosts.toml").unwrap_err();
        assert!(matches!(e, HostsError::HostCount { count: 65, .. }), "{e}");
        assert!(HostsFile::loopback(MAX_HOSTS, 1).validate().is_ok());
        assert!(HostsFile::loopback(0, 1).validate().is_err());
    }

    #[test]
    fn loopback_round_trips_through_toml() {
        let file = HostsFile::loopback(2, 17447);
        file.validate().unwrap();
        assert_eq!(file.hosts[0].listen.as_deref(), Some("tcp/127.0.0.1:17447"));
        assert_eq!(file.hosts[0].iox_root, None);
        assert_eq!(
            file.hosts[1].iox_root,
            Some(PathBuf::from("/tmp/iceoryx2-h1/"))
        );
        let text = file.to_toml();
        assert_eq!(HostsFile::from_toml(&text, "loopback").unwrap(), file);
    }

    #[test]
    fn load_reads_a_file_and_refuses_a_large_or_missing_one() {
        let dir = std::env::temp_dir().join(format!("swarmshow-hosts-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("hosts.toml");
        std::fs::write(&good, GOOD).unwrap();
        assert_eq!(HostsFile::load(&good).unwrap().hosts.len(), 2);
        let large = dir.join("large.toml");
        let padding = format!("{GOOD}\n#{}\n", "x".repeat(MAX_FILE_BYTES as usize));
        std::fs::write(&large, padding).unwrap();
        let e = HostsFile::load(&large).unwrap_err();
        assert!(matches!(e, HostsError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("larger than 1048576 bytes"), "{e}");
        let e = HostsFile::load(&dir.join("missing.toml")).unwrap_err();
        assert!(e.to_string().contains("missing.toml: cannot read"), "{e}");
        // A FIFO nobody writes to is refused at once, not waited on.
        let fifo = dir.join("fifo.toml");
        let c = std::ffi::CString::new(fifo.to_string_lossy().as_bytes()).unwrap();
        // SAFETY: mkfifo(3) of a NUL-terminated path in this test's own directory.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = HostsFile::load(&fifo).unwrap_err();
        assert!(matches!(e, HostsError::Parse { .. }), "{e}");
        assert!(
            e.to_string().contains("is a FIFO, not a regular file"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
