/*!
Sphere files read off the loop. A `collider_spheres` set names a file: the loop hands its path
to this reader's thread and answers the set when the file is read, so a large or slow file never
stalls the stepping or the clouds, and the file is parsed once (the check, the relation rule
and the colliders share the one set). The latest set wins: one read runs at a time and one
waits; a newer request replaces the waiting one, which is answered as superseded. Files are read
only where the [`Access`] allows: the start-up file's directory, the package's share directory,
and `sphere_file_dirs` ([`access`]).
*/

use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;

use crate::ros::params::error::SetError;
use crate::sphere_set::{SphereFileError, SphereSet};
use crate::textfile::Access;

/// What a read gave: the path asked for, and its set or why not.
pub type Read = (String, Result<Arc<SphereSet>, SphereFileError>);

/// The reader thread and the requests it has: one in progress, one waiting. `T` is what the
/// caller answers a request with (its service request and changes).
pub struct Loader<T> {
    jobs: Sender<String>,
    done: Receiver<Read>,
    in_progress: Option<T>,
    waiting: Option<(T, String)>,
}

impl<T> Loader<T> {
    /// Starts the reader thread, reading where `access` allows.
    pub fn new(access: Access) -> std::io::Result<Self> {
        let (jobs, rx) = channel::<String>();
        let (tx, done) = channel::<Read>();
        std::thread::Builder::new().name("sphere-files".into()).spawn(move || {
            while let Ok(path) = rx.recv() {
                let read = SphereSet::load(Path::new(&path), &access).map(Arc::new);
                if tx.send((path, read)).is_err() {
                    return;
                }
            }
        })?;
        Ok(Self { jobs, done, in_progress: None, waiting: None })
    }

    /// Asks for `path` to be read for `token`; returns the token it supersedes (a request that
    /// was waiting), for the caller to answer.
    pub fn submit(&mut self, token: T, path: String) -> Option<T> {
        if self.in_progress.is_none() {
            self.start(token, path);
            return None;
        }
        self.waiting.replace((token, path)).map(|(t, _)| t)
    }

    /// A finished read with its token, if one is done (never blocks); the waiting one starts.
    pub fn poll(&mut self) -> Option<(T, Read)> {
        let read = self.done.try_recv().ok()?;
        let token = self.in_progress.take()?;
        if let Some((t, p)) = self.waiting.take() {
            self.start(t, p);
        }
        Some((token, read))
    }

    fn start(&mut self, token: T, path: String) {
        // (A reader thread that is gone leaves the request in progress for good: the loop
        // still runs, and that set is never answered.)
        let _ = self.jobs.send(path);
        self.in_progress = Some(token);
    }
}

/// The refusal of a set whose sphere file was not read first (a caller's slip, said rather than
/// applying an empty robot).
pub fn not_read(path: &str) -> SetError {
    SetError::NotRead(crate::params::short(path))
}

/// Where a set over the network may read sphere files: the directory of the file the node
/// started with, the package's share directory under each `AMENT_PREFIX_PATH` prefix
/// (`prefixes`, as ROS finds a package's files), and each of `sphere_file_dirs`.
pub fn access(startup_file: &str, prefixes: &str, dirs: &[String]) -> Access {
    let mut allowed: Vec<(PathBuf, String)> = Vec::new();
    if let Some(d) = Path::new(startup_file).parent().filter(|_| !startup_file.is_empty()) {
        let d = if d.as_os_str().is_empty() { Path::new(".") } else { d };
        allowed.push((d.to_path_buf(), "the start-up collider_spheres file's directory".into()));
    }
    for prefix in prefixes.split(':').filter(|p| !p.is_empty()) {
        allowed.push((Path::new(prefix).join("share/particle_sim"), "the package's share directory".into()));
    }
    allowed.extend(dirs.iter().map(|d| (PathBuf::from(d), "sphere_file_dirs".to_string())));
    Access::within(allowed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wait<T>(l: &mut Loader<T>) -> (T, Read) {
        let t0 = std::time::Instant::now();
        loop {
            if let Some(r) = l.poll() {
                return r;
            }
            assert!(t0.elapsed().as_secs() < 10, "no read came back");
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }

    #[test]
    fn reads_come_back_in_order_and_the_latest_waiting_one_wins() {
        let dir = tempfile::tempdir().unwrap();
        let file = |name: &str, link: &str| {
            let p = dir.path().join(name);
            std::fs::write(&p, format!("collision_spheres:\n  {link}:\n    - {{center: [0, 0, 0], radius: 0.01}}\n")).unwrap();
            p.display().to_string()
        };
        let (a, b, c) = (file("a.yml", "la"), file("b.yml", "lb"), file("c.yml", "lc"));
        let mut l = Loader::new(Access::within([(dir.path().to_path_buf(), "test".into())])).unwrap();
        assert!(l.submit(1, a).is_none());
        assert!(l.submit(2, b).is_none());
        assert_eq!(l.submit(3, c), Some(2), "the waiting request is superseded");
        let (t, (_, r)) = wait(&mut l);
        assert_eq!((t, r.unwrap().links[0].name.as_str()), (1, "la"));
        let (t, (_, r)) = wait(&mut l);
        assert_eq!((t, r.unwrap().links[0].name.as_str()), (3, "lc"));
        assert!(l.submit(4, "/etc/passwd".into()).is_none());
        let (_, (_, r)) = wait(&mut l);
        assert!(matches!(r, Err(SphereFileError::File(crate::textfile::TextFileError::NotAllowed { .. }))));
    }

    #[test]
    fn access_names_each_directory_and_why() {
        let dir = tempfile::tempdir().unwrap();
        let startup = dir.path().join("arm.yml").display().to_string();
        let a = access(&startup, "/nonexistent/prefix", &[]);
        let e = a.check(Path::new("/etc/passwd")).unwrap_err().to_string();
        assert!(e.contains("the start-up collider_spheres file's directory"), "{e}");
        assert!(access("", "", &[]).check(Path::new("/etc/passwd")).unwrap_err().to_string().contains("(none)"));
    }
}
