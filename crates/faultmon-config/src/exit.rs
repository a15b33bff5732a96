//! Every exit code faultmon uses, in one place (sysexits.h where one fits). systemd's unit keys
//! on them: `RestartPreventExitStatus=64` (a bad config does not loop), `Restart=on-failure`
//! restarts on the others.

/// The exit codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    /// Done (stopped by a signal, a command that succeeded; `watch --once`: motion allowed;
    /// `reset`: confirmed).
    Success = 0,
    /// The answer is "no": `watch --once`, motion not allowed; `reset`, not confirmed; `soak`, a
    /// false alarm or no status.
    NotOk = 1,
    /// An invalid config or command line (`EX_USAGE`).
    Usage = 64,
    /// A config derived from recordings is invalid (`EX_DATAERR`): `tune` proposed values the
    /// config refuses.
    DataErr = 65,
    /// A recording cannot be read (`EX_NOINPUT`).
    NoInput = 66,
    /// The shared-memory ports cannot be set up or were lost (`EX_UNAVAILABLE`).
    Unavailable = 69,
    /// An internal failure: signal handlers, the WaitSet, `realtime.required`, starting a child
    /// (`EX_SOFTWARE`).
    Software = 70,
    /// An output file cannot be written (`EX_CANTCREAT`).
    CantCreate = 73,
}

impl Exit {
    /// Every code, for the README's table and its test.
    pub const ALL: [Exit; 8] = [
        Exit::Success,
        Exit::NotOk,
        Exit::Usage,
        Exit::DataErr,
        Exit::NoInput,
        Exit::Unavailable,
        Exit::Software,
        Exit::CantCreate,
    ];

    /// The numeric code.
    pub const fn code(self) -> u8 {
        self as u8
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(e: Exit) -> std::process::ExitCode {
        std::process::ExitCode::from(e.code())
    }
}
