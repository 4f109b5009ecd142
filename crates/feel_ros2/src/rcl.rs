//! The rig's topics over ROS 2's own client library (rcl), through the r2r
//! crate: feel is then an ordinary node of whatever middleware the ROS 2
//! environment it runs in selects (Fast DDS, Cyclone DDS, rmw_zenoh), with
//! the messages feel encodes itself passed as serialized CDR.
//!
//! r2r's node delivers subscriptions only while it spins: a thread spins it
//! and queues each spin's messages, all subscriptions at once, for their
//! subscribers.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use futures::{FutureExt, Stream, StreamExt};

use crate::Ros2Error;
use crate::bus::{Bus, Inlet, Outlet};
use crate::node::RosType;

type RawStream = Box<dyn Stream<Item = Vec<u8>> + Unpin + Send>;

fn rcl_error(what: &str, e: impl std::fmt::Display) -> Ros2Error {
    Ros2Error::Zenoh(format!("rcl: {what}: {e}"))
}

/// The QoS of feel's endpoints: reliable, volatile, keep last 10 (as over
/// rmw_zenoh).
fn qos() -> r2r::QosProfile {
    r2r::QosProfile::default().reliable().volatile().keep_last(10)
}

/// A latched topic's: reliable, transient local, keep last 1.
fn latched_qos() -> r2r::QosProfile {
    r2r::QosProfile::default().reliable().transient_local().keep_last(1)
}

/// What the spinning thread has taken and the subscribers not yet read:
/// one queue per subscription, filled a whole spin at a time, so a hand
/// state and the table state taken in the same spin reach the rig together
/// (the rig reads the table's after each hand state's).
#[derive(Default)]
struct Inbox {
    queues: Mutex<Vec<VecDeque<Vec<u8>>>>,
    arrived: Condvar,
}

/// A node over rcl.
pub struct RclNode {
    node: Arc<Mutex<r2r::Node>>,
    streams: Arc<Mutex<Vec<RawStream>>>,
    inbox: Arc<Inbox>,
    stop: Arc<AtomicBool>,
    spinner: Option<JoinHandle<()>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl RclNode {
    /// Creates the node `name` (namespace `/`) in a context of its own.
    pub fn open(name: &str) -> Result<RclNode, Ros2Error> {
        let context = r2r::Context::create().map_err(|e| rcl_error("creating a context", e))?;
        let node = r2r::Node::create(context, name, "").map_err(|e| rcl_error(&format!("node {name}"), e))?;
        let node = Arc::new(Mutex::new(node));
        let streams: Arc<Mutex<Vec<RawStream>>> = Arc::default();
        let inbox = Arc::new(Inbox::default());
        let stop = Arc::new(AtomicBool::new(false));
        let spinner = {
            let (node, streams, inbox, stop) =
                (Arc::clone(&node), Arc::clone(&streams), Arc::clone(&inbox), Arc::clone(&stop));
            std::thread::Builder::new()
                .name("rcl-spin".into())
                .spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        lock(&node).spin_once(Duration::from_millis(2));
                        let mut taken = false;
                        let mut queues = lock(&inbox.queues);
                        for (stream, queue) in lock(&streams).iter_mut().zip(queues.iter_mut()) {
                            while let Some(Some(bytes)) = stream.next().now_or_never() {
                                queue.push_back(bytes);
                                taken = true;
                            }
                        }
                        drop(queues);
                        if taken {
                            inbox.arrived.notify_all();
                        }
                    }
                })
                .map_err(|e| rcl_error("starting the spinning thread", e))?
        };
        Ok(RclNode { node, streams, inbox, stop, spinner: Some(spinner) })
    }
}

impl Drop for RclNode {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(spinner) = self.spinner.take() {
            let _ = spinner.join();
        }
    }
}

impl RclNode {
    fn publisher_with(
        &mut self,
        topic: &str,
        ty: &RosType,
        qos: r2r::QosProfile,
    ) -> Result<Box<dyn Outlet>, Ros2Error> {
        let publisher = lock(&self.node)
            .create_publisher_untyped(topic, ty.name, qos)
            .map_err(|e| rcl_error(&format!("publisher of {} on {topic}", ty.name), e))?;
        Ok(Box::new(RclPublisher { publisher, topic: topic.to_owned() }))
    }
}

impl Bus for RclNode {
    fn publisher(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Outlet>, Ros2Error> {
        self.publisher_with(topic, ty, qos())
    }

    fn latched_publisher(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Outlet>, Ros2Error> {
        self.publisher_with(topic, ty, latched_qos())
    }

    fn subscriber(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Inlet>, Ros2Error> {
        let stream = lock(&self.node)
            .subscribe_raw(topic, ty.name, qos())
            .map_err(|e| rcl_error(&format!("subscription to {} on {topic}", ty.name), e))?;
        // The queue first: the spinner pairs streams with queues in order.
        let mut queues = lock(&self.inbox.queues);
        let index = queues.len();
        queues.push(VecDeque::new());
        lock(&self.streams).push(Box::new(stream));
        drop(queues);
        Ok(Box::new(RclSubscriber {
            inbox: Arc::clone(&self.inbox),
            index,
            stop: Arc::clone(&self.stop),
            topic: topic.to_owned(),
        }))
    }
}

struct RclPublisher {
    publisher: r2r::PublisherUntyped,
    topic: String,
}

impl Outlet for RclPublisher {
    fn put(&self, cdr: Vec<u8>) -> Result<(), Ros2Error> {
        self.publisher.publish_raw(&cdr).map_err(|e| rcl_error(&format!("publishing on {}", self.topic), e))
    }

    fn wait_for_subscriber(&self, timeout: Duration) -> Result<bool, Ros2Error> {
        let start = Instant::now();
        loop {
            let count = self
                .publisher
                .get_inter_process_subscription_count()
                .map_err(|e| rcl_error(&format!("subscribers of {}", self.topic), e))?;
            if count > 0 {
                return Ok(true);
            }
            if start.elapsed() >= timeout {
                return Ok(false);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

struct RclSubscriber {
    inbox: Arc<Inbox>,
    index: usize,
    /// The node's stop flag: once set, nothing more arrives.
    stop: Arc<AtomicBool>,
    topic: String,
}

impl RclSubscriber {
    fn stopped(&self) -> Ros2Error {
        Ros2Error::Zenoh(format!("rcl: {}: the node stopped spinning", self.topic))
    }
}

impl Inlet for RclSubscriber {
    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Vec<u8>>, Ros2Error> {
        let deadline = Instant::now() + timeout;
        let mut queues = lock(&self.inbox.queues);
        loop {
            if let Some(bytes) = queues[self.index].pop_front() {
                return Ok(Some(bytes));
            }
            if self.stop.load(Ordering::Relaxed) {
                return Err(self.stopped());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            queues = self
                .inbox
                .arrived
                .wait_timeout(queues, left)
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .0;
        }
    }

    fn try_recv(&self) -> Result<Option<Vec<u8>>, Ros2Error> {
        match lock(&self.inbox.queues)[self.index].pop_front() {
            Some(bytes) => Ok(Some(bytes)),
            None if self.stop.load(Ordering::Relaxed) => Err(self.stopped()),
            None => Ok(None),
        }
    }
}
