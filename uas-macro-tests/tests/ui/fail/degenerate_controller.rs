// A realizable machine whose controller never grants gets a degenerate-controller warning,
// one whose assumptions no run satisfies a vacuous-win warning (denied here, so
// that they show); `allow = "degenerate"` silences the first kind on the second machine.
//
// The same call twice: the second expansion is a cache hit of the first (the in-process
// memo; the first may be a hit of the disk cache), and its warnings must point at its own
// clauses, with its own lines in the notes, not at the whole call.
#![deny(deprecated)]

mod first {
    uas_runtime::gr1! {
        machine Idle {
            env { req: bool }
            sys { grant: bool }
            guarantee { only_on_request: always next(grant) -> next(req); }
        }

        #[gr1(allow = "degenerate")]
        machine IdleOnPurpose {
            env { req: bool }
            sys { grant: bool }
            guarantee { only_on_request: always next(grant) -> next(req); }
        }

        machine Vacuous {
            env { req: bool }
            sys { grant: bool }
            assume { silent: always !next(req); asking: infinitely_often req; }
            guarantee { always next(grant) <-> next(req); }
        }
    }

    pub fn run() {
        let mut m = Idle::new();
        let _ = m.step(&idle::Inputs { req: true }).map(|o| o.grant);
    }
}

mod second {
    // Moved: two lines lower and indented further than in `first`.

    uas_runtime::gr1! {
            machine Idle {
                env { req: bool }
                sys { grant: bool }
                guarantee { only_on_request: always next(grant) -> next(req); }
            }

            #[gr1(allow = "degenerate")]
            machine IdleOnPurpose {
                env { req: bool }
                sys { grant: bool }
                guarantee { only_on_request: always next(grant) -> next(req); }
            }

            machine Vacuous {
                env { req: bool }
                sys { grant: bool }
                assume { silent: always !next(req); asking: infinitely_often req; }
                guarantee { always next(grant) <-> next(req); }
            }
    }

    pub fn run() {
        let mut m = IdleOnPurpose::new();
        let _ = m.step(&idle_on_purpose::Inputs { req: true }).map(|o| o.grant);
    }
}

fn main() {
    first::run();
    second::run();
}
