/* SPDX-License-Identifier: MIT */
/* cap_libcamera: the "libcamera:<id>" source, C++ behind the C ops table.
 *
 * Design: open starts a CameraManager, acquires the camera, configures one VideoRecording
 * stream in a YUV format whose first plane is luma (YUV420, NV12, else whatever validate()
 * leaves if it is one of those), allocates a few buffers and queues one request per buffer.
 * requestCompleted runs on libcamera's own thread: it only pushes the request on a queue under
 * a mutex and signals the condition variable lc_next waits on (doing work there stalls the
 * pipeline). lc_next lends the luma plane in place (mmap'ed once per buffer) and lc_release
 * requeues the request. Every entry point catches exceptions and returns a negative errno. */
#include "capture/cap_backend.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <libcamera/libcamera.h>

#define LOG_TAG "capture"
extern "C" {
#include "common/log.h" /* a C header without its own extern "C" */
}

using namespace libcamera;

namespace {

struct Mapping {
	void *addr = MAP_FAILED;
	size_t length = 0;
};

struct LcSource {
	struct cap_source base; /* first: the C side sees only this */
	std::unique_ptr<CameraManager> cm;
	std::shared_ptr<Camera> camera;
	std::unique_ptr<CameraConfiguration> config;
	std::unique_ptr<FrameBufferAllocator> allocator;
	std::vector<std::unique_ptr<Request>> requests;
	std::map<const FrameBuffer *, Mapping> maps;
	Stream *stream = nullptr;
	bool acquired = false, started = false;
	std::mutex lock;
	std::condition_variable ready;
	std::deque<Request *> done; /* filled on libcamera's thread */
	bool disconnected = false, reported = false;
	Request *lent = nullptr;
	struct frame frame = {};
	unsigned last_seq = 0;
	bool have_seq = false;
	std::string id;

	void on_complete(Request *request)
	{
		/* libcamera's thread: hand over, nothing else. */
		if (request->status() == Request::RequestCancelled)
			return;
		std::lock_guard<std::mutex> g(lock);
		done.push_back(request);
		ready.notify_one();
	}

	void on_disconnect()
	{
		std::lock_guard<std::mutex> g(lock);
		disconnected = true;
		ready.notify_one();
	}
};

void quiet_logging()
{
	/* libcamera logs INFO and WARN lines (no IPA modules, its version) to stderr by default;
	 * its logger reads this once, on first use. A user's own setting wins. */
	setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
}

void teardown(LcSource *s)
{
	if (s->started)
		s->camera->stop();
	s->started = false;
	for (auto &m : s->maps)
		if (m.second.addr != MAP_FAILED)
			munmap(m.second.addr, m.second.length);
	s->maps.clear();
	s->requests.clear();
	if (s->allocator && s->stream)
		s->allocator->free(s->stream);
	s->allocator.reset();
	if (s->camera) {
		s->camera->requestCompleted.disconnect(s);
		s->camera->disconnected.disconnect(s);
		if (s->acquired)
			s->camera->release();
	}
	s->acquired = false;
	s->camera.reset();
	s->config.reset();
	if (s->cm)
		s->cm->stop();
	s->cm.reset();
}

int start_camera(LcSource *s, const struct cap_uri *uri)
{
	s->cm = std::make_unique<CameraManager>();
	if (s->cm->start() < 0) {
		log_error("libcamera: the camera manager did not start");
		return -EIO;
	}
	if (s->cm->cameras().empty()) {
		log_error("libcamera: no cameras (none found by libcamera's pipeline handlers)");
		return -ENODEV;
	}
	s->camera = s->id.empty() ? s->cm->cameras()[0] : s->cm->get(s->id);
	if (!s->camera) {
		log_error("libcamera: no camera '%s' (mocap devices lists them)", s->id.c_str());
		return -ENODEV;
	}
	if (s->camera->acquire() < 0) {
		log_error("libcamera: %s is in use", s->camera->id().c_str());
		return -EBUSY;
	}
	s->acquired = true;
	s->config = s->camera->generateConfiguration({ StreamRole::VideoRecording });
	if (!s->config || s->config->empty()) {
		log_error("libcamera: %s offers no video stream", s->camera->id().c_str());
		return -EINVAL;
	}
	StreamConfiguration &sc = s->config->at(0);
	sc.pixelFormat = formats::YUV420;
	if (uri->cfg.width && uri->cfg.height)
		sc.size = Size(uri->cfg.width, uri->cfg.height);
	sc.bufferCount = uri->cfg.n_buffers ? uri->cfg.n_buffers : 4;
	if (s->config->validate() == CameraConfiguration::Invalid) {
		log_error("libcamera: %s: no usable configuration", s->camera->id().c_str());
		return -EINVAL;
	}
	if (sc.pixelFormat != formats::YUV420 && sc.pixelFormat != formats::NV12 &&
	    sc.pixelFormat != formats::NV21 && sc.pixelFormat != formats::R8) {
		log_error("libcamera: %s: format %s has no luma plane first", s->camera->id().c_str(),
			  sc.pixelFormat.toString().c_str());
		return -EINVAL;
	}
	if (s->camera->configure(s->config.get()) < 0) {
		log_error("libcamera: %s: configure failed", s->camera->id().c_str());
		return -EIO;
	}
	s->stream = sc.stream();
	s->allocator = std::make_unique<FrameBufferAllocator>(s->camera);
	if (s->allocator->allocate(s->stream) < 0) {
		log_error("libcamera: %s: cannot allocate buffers", s->camera->id().c_str());
		return -ENOMEM;
	}
	for (const std::unique_ptr<FrameBuffer> &buf : s->allocator->buffers(s->stream)) {
		std::unique_ptr<Request> req = s->camera->createRequest();
		const FrameBuffer::Plane &p = buf->planes()[0];
		Mapping m;

		if (!req || req->addBuffer(s->stream, buf.get()) < 0)
			return -ENOMEM;
		m.length = p.offset + p.length;
		m.addr = mmap(nullptr, m.length, PROT_READ, MAP_SHARED, p.fd.get(), 0);
		if (m.addr == MAP_FAILED) {
			log_error("libcamera: mmap: %s", strerror(errno));
			return -errno;
		}
		s->maps[buf.get()] = m;
		s->requests.push_back(std::move(req));
	}
	s->camera->requestCompleted.connect(s, &LcSource::on_complete);
	s->camera->disconnected.connect(s, &LcSource::on_disconnect);
	if (s->camera->start() < 0) {
		log_error("libcamera: %s: start failed", s->camera->id().c_str());
		return -EIO;
	}
	s->started = true;
	for (std::unique_ptr<Request> &req : s->requests)
		if (s->camera->queueRequest(req.get()) < 0)
			return -EIO;
	s->frame.width = sc.size.width;
	s->frame.height = sc.size.height;
	s->frame.stride = sc.stride;
	snprintf(s->base.description, sizeof(s->base.description), "libcamera %s %s %ux%u",
		 s->camera->id().c_str(), sc.pixelFormat.toString().c_str(), sc.size.width, sc.size.height);
	return 0;
}

void lc_close(struct cap_source *base)
{
	LcSource *s = reinterpret_cast<LcSource *>(base);
	try {
		teardown(s);
	} catch (...) {
	}
	delete s;
}

int lc_open(const struct cap_uri *uri, struct cap_source **out)
{
	LcSource *s = nullptr;
	try {
		s = new LcSource();
		s->base.ops = &cap_libcamera_ops;
		s->base.live = true;
		s->id = uri->path;
		quiet_logging();
		int err = start_camera(s, uri);
		if (err < 0) {
			lc_close(&s->base);
			return err;
		}
		log_info("%s", s->base.description);
		*out = &s->base;
		return 0;
	} catch (const std::exception &e) {
		log_error("libcamera: %s", e.what());
	} catch (...) {
		log_error("libcamera: unexpected exception");
	}
	if (s)
		lc_close(&s->base);
	return -EIO;
}

int lc_next(struct cap_source *base, int timeout_ms, const struct frame **out)
{
	LcSource *s = reinterpret_cast<LcSource *>(base);
	try {
		std::unique_lock<std::mutex> g(s->lock);
		for (;;) {
			auto have = [s] { return !s->done.empty() || s->disconnected; };
			if (timeout_ms < 0)
				s->ready.wait(g, have);
			else if (!s->ready.wait_for(g, std::chrono::milliseconds(timeout_ms), have))
				return -EAGAIN;
			if (s->disconnected) {
				if (s->reported)
					return -EAGAIN; /* libcamera tells of a return only through udev */
				s->reported = true;
				s->base.stats.disconnects++;
				log_warn("libcamera: %s disconnected", s->id.c_str());
				return -ENODEV;
			}
			Request *req = s->done.front();
			s->done.pop_front();
			g.unlock();
			FrameBuffer *buf = req->buffers().begin()->second;
			const FrameMetadata &md = buf->metadata();
			if (md.status != FrameMetadata::FrameSuccess) {
				s->base.stats.error_buffers++;
				req->reuse(Request::ReuseBuffers);
				s->camera->queueRequest(req);
				g.lock();
				continue;
			}
			s->frame.dropped = 0;
			if (s->have_seq && md.sequence > s->last_seq + 1) {
				s->frame.dropped = md.sequence - s->last_seq - 1;
				s->base.stats.dropped += s->frame.dropped;
			}
			s->have_seq = true;
			s->last_seq = md.sequence;
			s->frame.sequence = md.sequence;
			s->frame.timestamp_ns = (int64_t)md.timestamp;
			s->frame.luma = static_cast<const uint8_t *>(s->maps[buf].addr) + buf->planes()[0].offset;
			s->frame.flags = 0;
			s->lent = req;
			*out = &s->frame;
			return 0;
		}
	} catch (...) {
		return -EIO;
	}
}

void lc_release(struct cap_source *base, const struct frame *)
{
	LcSource *s = reinterpret_cast<LcSource *>(base);
	try {
		if (s->lent) {
			s->lent->reuse(Request::ReuseBuffers);
			s->camera->queueRequest(s->lent);
		}
	} catch (...) {
	}
	s->lent = nullptr;
}

int lc_list(void *fp_, const struct cap_listing_options *)
{
	FILE *fp = static_cast<FILE *>(fp_);
	try {
		quiet_logging();
		CameraManager cm;
		int n = 0;
		if (cm.start() < 0)
			return -EIO;
		for (const std::shared_ptr<Camera> &cam : cm.cameras()) {
			fprintf(fp, "libcamera:%s\n", cam->id().c_str());
			std::unique_ptr<CameraConfiguration> cfg =
				cam->generateConfiguration({ StreamRole::VideoRecording });
			if (cfg && !cfg->empty()) {
				const StreamFormats &f = cfg->at(0).formats();
				for (const PixelFormat &pf : f.pixelformats()) {
					fprintf(fp, "  format %s:", pf.toString().c_str());
					for (const Size &sz : f.sizes(pf))
						fprintf(fp, " %ux%u", sz.width, sz.height);
					fputc('\n', fp);
				}
			}
			n++;
		}
		cm.stop();
		return n;
	} catch (...) {
		return -EIO;
	}
}

} /* namespace */

extern "C" const struct cap_backend_ops cap_libcamera_ops = {
	"libcamera", lc_open, lc_next, lc_release, lc_close, nullptr, nullptr, lc_list,
};
