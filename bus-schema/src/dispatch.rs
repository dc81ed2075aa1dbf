//! Runs generic code for a topic known only by index at run time.

/// `dispatch_topic!(index, |topic| expr)` evaluates `expr` with `topic` bound to the typed
/// [`Topic`](crate::Topic) constant of that index, and gives `Some(result)`, or `None` for an
/// index beyond the schema. Tools (echo, bridge, recorder) use it to instantiate their
/// generic code once per message type. A test checks it covers every topic.
#[macro_export]
macro_rules! dispatch_topic {
    ($index:expr, |$topic:ident| $body:expr) => {{
        let index: usize = $index;
        $crate::dispatch_topic!(@arms index, $topic, $body,
            WIND POSE CAMERA_FIX COMPASS RUDDER_CMD RUDDER_STATE SAIL_CMD SAIL_STATE SAIL_FORCE
            MOTOR_CMD MOTOR_STATE POWER ENERGY NAV EVENTS BOAT_EVENTS HEARTBEAT TICK STEP_DONE)
    }};
    (@arms $index:ident, $topic:ident, $body:expr, $($konst:ident)*) => {
        $(
            if $index == $crate::$konst.index {
                let $topic = $crate::$konst;
                Some($body)
            } else
        )* {
            None
        }
    };
}
