//! The blocking client: [`crate::Client`] on a runtime of its own, the same
//! calls, for programs without an async runtime.

use super::*;

/// [`super::Client`] on a runtime of its own (one worker thread): each call
/// blocks the calling thread until it is answered, with the same waits.
/// Call it from outside any tokio runtime (where `block_on` panics).
pub struct Client {
    runtime: tokio::runtime::Runtime,
    inner: super::Client,
}

impl Client {
    /// [`super::Client::connect`]; [`ClientError::Zenoh`] also when the
    /// runtime cannot be built.
    pub fn connect(endpoint: &str, cell: &str) -> Result<Client, ClientError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .map_err(zenoh_error)?;
        let inner = runtime.block_on(super::Client::connect(endpoint, cell))?;
        Ok(Client { runtime, inner })
    }

    /// [`super::Client::plan`].
    pub fn plan(&self, request: &PlanRequest) -> Result<PlanResult, ClientError> {
        self.runtime.block_on(self.inner.plan(request))
    }

    /// [`super::Client::resent`].
    pub fn resent(&self) -> u64 {
        self.inner.resent()
    }

    /// [`super::Client::objects`].
    pub fn objects(&self) -> Result<ObjectList, ClientError> {
        self.runtime.block_on(self.inner.objects())
    }

    /// [`super::Client::precompute`].
    pub fn precompute(
        &self,
        objects: &[String],
        timeout: Duration,
        on_progress: impl FnMut(Progress),
    ) -> Result<Vec<Precomputed>, ClientError> {
        self.runtime.block_on(self.inner.precompute(objects, timeout, on_progress))
    }

    /// [`super::Client::grasps`].
    pub fn grasps(&self, gripper: &str, object: &str) -> Result<GraspResource, ClientError> {
        self.runtime.block_on(self.inner.grasps(gripper, object))
    }

    /// [`super::Client::servers`].
    pub fn servers(&self) -> Result<Vec<String>, ClientError> {
        self.runtime.block_on(self.inner.servers())
    }

    /// [`super::Client::server_status`].
    pub fn server_status(&self) -> Result<Vec<ServerStatus>, ClientError> {
        self.runtime.block_on(self.inner.server_status())
    }

    /// The async client, for what this wrapper has no call for (its
    /// session, its writes); its async calls need a tokio runtime of the
    /// caller's.
    pub fn inner(&self) -> &super::Client {
        &self.inner
    }
}
