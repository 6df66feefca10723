/*!
What a set must read before it applies, read off the loop: a `collider_spheres` set names a
file, a `robot_description` (or `sphere_fit_tolerance`) set a URDF whose meshes are read and
whose collision geometry is fitted with spheres. The loop hands the set's [`Job`]s to this
reader's thread and answers the set when they are done, so a large or slow file or fit never
stalls the stepping or the clouds, and each input is parsed once (the check, the relation rule
and the colliders share the one set). The latest set wins: one read runs at a time and one
waits; a newer request replaces the waiting one, which is answered as superseded. Files are read
only where the [`Access`] allows: the start-up file's directory, the package's share directory,
and `sphere_file_dirs` ([`access`]); meshes where the [`MeshResolver`] allows (the ament
prefixes' share directories, `ROS_PACKAGE_PATH`, the description file's directory).
*/

use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;

use crate::robot::mesh::MeshResolver;
use crate::robot::{self, FitOptions};
use crate::ros::params::checks::MAX_SINGLE_SPHERES;
use crate::ros::params::error::SetError;
use crate::sphere_set::SphereSet;
use crate::textfile::Access;

/// Something a set reads before it is applied.
#[derive(Clone, Debug, PartialEq)]
pub enum Job {
    /// The `collider_spheres` file at this path.
    Spheres(String),
    /// The spheres of this URDF within this tolerance (m).
    Robot {
        /// The URDF.
        text: Arc<str>,
        /// `sphere_fit_tolerance`.
        tolerance: f64,
    },
}

/// A job done: the job, and its sphere set or why not.
pub type Read = (Job, Result<Arc<SphereSet>, SetError>);

/// Does one job: reads the sphere file where `access` allows, or fits the robot (its meshes
/// where `meshes` allows) within the spheres the engine has beside the single ones.
pub fn run(job: &Job, access: &Access, meshes: &MeshResolver) -> Result<Arc<SphereSet>, SetError> {
    match job {
        Job::Spheres(path) => Ok(Arc::new(SphereSet::load(Path::new(path), access)?)),
        Job::Robot { text, tolerance } => {
            let t0 = std::time::Instant::now();
            let model = robot::parse(text)?;
            let budget = crate::layout::MAX_SPHERES - 1 - MAX_SINGLE_SPHERES;
            let fitted = robot::fit_robot(&model, meshes, FitOptions { tolerance: *tolerance as f32, budget })?;
            let mut set = fitted.set;
            set.notes = vec![format!(
                "robot '{}', {} mesh files, fitted within {} m in {:.2} s",
                crate::registry::short(&model.name),
                fitted.meshes,
                fitted.tolerance,
                t0.elapsed().as_secs_f64()
            )];
            Ok(Arc::new(set))
        }
    }
}

/// The reader thread and the requests it has: one in progress, one waiting. `T` is what the
/// caller answers a request with (its service request and changes).
pub struct Loader<T> {
    jobs: Sender<Vec<Job>>,
    done: Receiver<Vec<Read>>,
    in_progress: Option<T>,
    waiting: Option<(T, Vec<Job>)>,
}

impl<T> Loader<T> {
    /// Starts the reader thread, reading sphere files where `access` allows and meshes where
    /// `meshes` does.
    pub fn new(access: Access, meshes: MeshResolver) -> std::io::Result<Self> {
        let (jobs, rx) = channel::<Vec<Job>>();
        let (tx, done) = channel::<Vec<Read>>();
        std::thread::Builder::new().name("set-reader".into()).spawn(move || {
            while let Ok(batch) = rx.recv() {
                let reads = batch.into_iter().map(|j| (j.clone(), run(&j, &access, &meshes))).collect();
                if tx.send(reads).is_err() {
                    return;
                }
            }
        })?;
        Ok(Self { jobs, done, in_progress: None, waiting: None })
    }

    /// Asks for `jobs` to be done for `token`; returns the token it supersedes (a request that
    /// was waiting), for the caller to answer.
    pub fn submit(&mut self, token: T, jobs: Vec<Job>) -> Option<T> {
        if self.in_progress.is_none() {
            self.start(token, jobs);
            return None;
        }
        self.waiting.replace((token, jobs)).map(|(t, _)| t)
    }

    /// A finished request with its token, if one is done (never blocks); the waiting one starts.
    pub fn poll(&mut self) -> Option<(T, Vec<Read>)> {
        let reads = self.done.try_recv().ok()?;
        let token = self.in_progress.take()?;
        if let Some((t, j)) = self.waiting.take() {
            self.start(t, j);
        }
        Some((token, reads))
    }

    fn start(&mut self, token: T, jobs: Vec<Job>) {
        // (A reader thread that is gone leaves the request in progress for good: the loop
        // still runs, and that set is never answered.)
        let _ = self.jobs.send(jobs);
        self.in_progress = Some(token);
    }
}

/// The refusal of a set whose input was not read first (a caller's slip, said rather than
/// applying an empty robot).
pub fn not_read(what: &'static str, shown: &str) -> SetError {
    SetError::NotRead { what, shown: crate::params::short(shown) }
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

    use crate::sphere_set::SphereFileError;

    fn wait<T>(l: &mut Loader<T>) -> (T, Vec<Read>) {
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
        let mut l = Loader::new(Access::within([(dir.path().to_path_buf(), "test".into())]), MeshResolver::default()).unwrap();
        let one = |p: String| vec![Job::Spheres(p)];
        assert!(l.submit(1, one(a)).is_none());
        assert!(l.submit(2, one(b)).is_none());
        assert_eq!(l.submit(3, one(c)), Some(2), "the waiting request is superseded");
        let first = |(t, mut r): (i32, Vec<Read>)| (t, r.remove(0).1);
        let (t, r) = first(wait(&mut l));
        assert_eq!((t, r.unwrap().links[0].name.as_str()), (1, "la"));
        let (t, r) = first(wait(&mut l));
        assert_eq!((t, r.unwrap().links[0].name.as_str()), (3, "lc"));
        assert!(l.submit(4, one("/etc/passwd".into())).is_none());
        let (_, r) = first(wait(&mut l));
        assert!(matches!(r, Err(SetError::SphereFile(SphereFileError::File(crate::textfile::TextFileError::NotAllowed { .. })))));
        // A robot: fitted, its time and tolerance said in the set's note.
        let urdf = r#"<robot name="r"><link name="l"><collision><geometry><sphere radius="0.1"/></geometry></collision></link></robot>"#;
        assert!(l.submit(5, vec![Job::Robot { text: urdf.into(), tolerance: 0.005 }]).is_none());
        let (_, r) = first(wait(&mut l));
        let set = r.unwrap();
        assert_eq!((set.links[0].name.as_str(), set.links[0].spheres.as_slice()), ("l", &[(glam::Vec3::ZERO, 0.1)][..]));
        assert!(set.notes[0].contains("robot 'r', 0 mesh files, fitted within 0.005 m"), "{:?}", set.notes);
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
