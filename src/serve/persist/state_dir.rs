//! `state_dir`: one snapshot file per session, `<id>.session`, replaced atomically (a temp
//! file, fsync, rename, fsync of the directory), so after a crash each file holds either the
//! previous timestep's state or the new one, never a mix.
use anyhow::{Context, Result};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

const EXTENSION: &str = "session";
const TEMP_EXTENSION: &str = "session.tmp";

#[derive(Debug, Clone)]
pub struct StateDir {
    dir: PathBuf,
}

impl StateDir {
    /// Creates the directory if it is missing and checks that it can be written.
    pub fn open(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| {
            format!("serve config `state_dir`: cannot create {}", dir.display())
        })?;
        let probe = dir.join(".write-probe");
        File::create(&probe)
            .and_then(|_| std::fs::remove_file(&probe))
            .with_context(|| {
                format!(
                    "serve config `state_dir`: cannot write in {}",
                    dir.display()
                )
            })?;
        Ok(Self {
            dir: dir.to_path_buf(),
        })
    }

    pub fn file_of(&self, session_id: &str) -> PathBuf {
        self.dir.join(format!("{session_id}.{EXTENSION}"))
    }

    /// Replaces the session's file with `bytes`; when this returns, they are on disk.
    pub fn save(&self, session_id: &str, bytes: &[u8]) -> Result<()> {
        let file = self.file_of(session_id);
        let temp = self.dir.join(format!("{session_id}.{TEMP_EXTENSION}"));
        let written = (|| {
            let mut out = File::create(&temp)?;
            out.write_all(bytes)?;
            out.sync_all()?;
            std::fs::rename(&temp, &file)?;
            self.sync_dir()
        })();
        if written.is_err() {
            let _ = std::fs::remove_file(&temp);
        }
        written.with_context(|| format!("cannot save session state to {}", file.display()))
    }

    pub fn remove(&self, session_id: &str) -> Result<()> {
        let file = self.file_of(session_id);
        match std::fs::remove_file(&file) {
            Ok(()) => self.sync_dir(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(e),
        }
        .with_context(|| format!("cannot remove session state {}", file.display()))
    }

    /// The renames and removals in the directory are durable only once it is synced too.
    fn sync_dir(&self) -> std::io::Result<()> {
        File::open(&self.dir)?.sync_all()
    }

    /// Every session file, by name. Temp files a crash left behind are deleted: the file
    /// they were to replace still holds the state before them.
    pub fn session_files(&self) -> Result<Vec<PathBuf>> {
        let entries = std::fs::read_dir(&self.dir)
            .with_context(|| format!("cannot list `state_dir` {}", self.dir.display()))?;
        let mut files = Vec::new();
        for entry in entries {
            let path = entry?.path();
            let name = path
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or_default();
            if name.ends_with(&format!(".{TEMP_EXTENSION}")) {
                let _ = std::fs::remove_file(&path);
            } else if path.extension().is_some_and(|e| e == EXTENSION) && path.is_file() {
                files.push(path);
            }
        }
        files.sort();
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saves_replace_remove_and_list_only_session_files() {
        let dir = tempfile::tempdir().unwrap();
        let state = StateDir::open(&dir.path().join("state")).unwrap();
        state.save("a", b"one").unwrap();
        state.save("a", b"two").unwrap();
        state.save("b", b"three").unwrap();
        std::fs::write(dir.path().join("state/c.session.tmp"), b"half").unwrap();
        std::fs::write(dir.path().join("state/notes.txt"), b"not ours").unwrap();
        assert_eq!(std::fs::read(state.file_of("a")).unwrap(), b"two");
        assert_eq!(
            state.session_files().unwrap(),
            [state.file_of("a"), state.file_of("b")]
        );
        assert!(!dir.path().join("state/c.session.tmp").exists());
        state.remove("a").unwrap();
        state.remove("a").unwrap();
        assert_eq!(state.session_files().unwrap(), [state.file_of("b")]);
    }
}
