// libpipescan_video: video files behind C entry points, loaded by io/video.cpp with dlopen only
// when a video is read or written (like libpipescan_imgcodecs: FFmpeg's libraries would cost
// every tool's start-up). FFmpeg's libavformat/libavcodec directly, the library OpenCV's videoio
// backend wraps, because Debian's OpenCV 4.6 gets two things wrong that matter here: its
// VideoWriter fixes H.264 at CRF 23 and ignores a bit rate, and its VideoCapture's
// CAP_PROP_POS_MSEC is wrong for the frames flushed at the end of a stream with B-frames
// (their times come out a frame or more early). docs/ingest.md#video.
#include <opencv2/core.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>

namespace {

void set_error(char* err, size_t n, const std::string& what) {
  if (err && n) std::snprintf(err, n, "%s", what.c_str());
}

std::string av_error(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

struct Writer {
  AVFormatContext* fmt = nullptr;
  AVCodecContext* enc = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  int64_t next_pts = 0;
  bool header_written = false;
  std::string codec;

  ~Writer() {
    if (sws) sws_freeContext(sws);
    if (frame) av_frame_free(&frame);
    if (packet) av_packet_free(&packet);
    if (enc) avcodec_free_context(&enc);
    if (fmt) {
      if (fmt->pb && !(fmt->oformat->flags & AVFMT_NOFILE)) avio_closep(&fmt->pb);
      avformat_free_context(fmt);
    }
  }

  // Sends `f` (nullptr: flush) and writes every packet the encoder gives back.
  int drain(AVFrame* f) {
    int rc = avcodec_send_frame(enc, f);
    if (rc < 0) return rc;
    for (;;) {
      rc = avcodec_receive_packet(enc, packet);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return 0;
      if (rc < 0) return rc;
      av_packet_rescale_ts(packet, enc->time_base, stream->time_base);
      packet->stream_index = stream->index;
      rc = av_interleaved_write_frame(fmt, packet);
      if (rc < 0) return rc;
    }
  }
};

struct Reader {
  AVFormatContext* fmt = nullptr;
  AVCodecContext* dec = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  int stream = -1;
  double time_base_s = 0, fps = 0;
  int64_t start_pts = 0;
  long frames = 0, next_index = 0;
  bool draining = false, done = false;

  ~Reader() {
    if (sws) sws_freeContext(sws);
    if (frame) av_frame_free(&frame);
    if (packet) av_packet_free(&packet);
    if (dec) avcodec_free_context(&dec);
    if (fmt) avformat_close_input(&fmt);
  }

  // The decoded frame as BGR and its presentation time (best-effort: the container's pts, else
  // the decoder's guess, else the frame count over the rate).
  void convert(cv::Mat& out, double& t_ms) {
    out.create(frame->height, frame->width, CV_8UC3);
    sws = sws_getCachedContext(sws, frame->width, frame->height, AVPixelFormat(frame->format), frame->width,
                               frame->height, AV_PIX_FMT_BGR24, SWS_BICUBIC | SWS_ACCURATE_RND, nullptr, nullptr,
                               nullptr);
    uint8_t* dst[1] = {out.data};
    const int stride[1] = {int(out.step[0])};
    sws_scale(sws, frame->data, frame->linesize, 0, frame->height, dst, stride);
    const int64_t pts = frame->best_effort_timestamp;
    if (pts != AV_NOPTS_VALUE && time_base_s > 0) t_ms = 1000.0 * double(pts - start_pts) * time_base_s;
    else t_ms = fps > 0 ? 1000.0 * double(next_index) / fps : 0;
    ++next_index;
  }

  int next(cv::Mat& out, double& t_ms, std::string& err) {
    while (!done) {
      int rc = avcodec_receive_frame(dec, frame);
      if (rc == 0) {
        convert(out, t_ms);
        av_frame_unref(frame);
        return 1;
      }
      if (rc == AVERROR_EOF) return done = true, 0;
      if (rc != AVERROR(EAGAIN)) return err = "frame " + std::to_string(next_index) + ": " + av_error(rc), -1;
      if (draining) return done = true, 0;
      // Feed the decoder the next packet of the video stream (at the end: flush it).
      for (;;) {
        rc = av_read_frame(fmt, packet);
        if (rc == AVERROR_EOF) {
          draining = true;
          avcodec_send_packet(dec, nullptr);
          break;
        }
        if (rc < 0) return err = "reading after frame " + std::to_string(next_index) + ": " + av_error(rc), -1;
        if (packet->stream_index != stream) {
          av_packet_unref(packet);
          continue;
        }
        rc = avcodec_send_packet(dec, packet);
        av_packet_unref(packet);
        if (rc < 0 && rc != AVERROR(EAGAIN))
          return err = "decoding after frame " + std::to_string(next_index) + ": " + av_error(rc), -1;
        break;
      }
    }
    return 0;
  }
};

int open_reader(Reader& r, const char* path, std::string& err) {
  int rc = avformat_open_input(&r.fmt, path, nullptr, nullptr);
  if (rc < 0) return err = "FFmpeg cannot open it: " + av_error(rc), -1;
  if ((rc = avformat_find_stream_info(r.fmt, nullptr)) < 0) return err = "no stream information: " + av_error(rc), -1;
  const AVCodec* codec = nullptr;
  r.stream = av_find_best_stream(r.fmt, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
  if (r.stream < 0 || !codec) return err = "no video stream FFmpeg can decode", -1;
  AVStream* st = r.fmt->streams[r.stream];
  r.time_base_s = av_q2d(st->time_base);
  r.start_pts = st->start_time != AV_NOPTS_VALUE ? st->start_time : 0;
  const AVRational rate = av_guess_frame_rate(r.fmt, st, nullptr);
  r.fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0;
  r.frames = long(st->nb_frames);
  r.dec = avcodec_alloc_context3(codec);
  r.frame = av_frame_alloc();
  r.packet = av_packet_alloc();
  if (!r.dec || !r.frame || !r.packet) return err = "out of memory", -1;
  if ((rc = avcodec_parameters_to_context(r.dec, st->codecpar)) < 0) return err = av_error(rc), -1;
  r.dec->thread_count = 1;
  if ((rc = avcodec_open2(r.dec, codec, nullptr)) < 0) return err = "cannot open the decoder: " + av_error(rc), -1;
  return 0;
}

// The encoder: libx264 for "h264" (when FFmpeg has it), FFmpeg's own MPEG-4 part 2 for "mpeg4"
// or as the fallback; nullptr when neither exists.
const AVCodec* find_encoder(const std::string& want, std::string* used) {
  if (want == "h264") {
    if (const AVCodec* c = avcodec_find_encoder_by_name("libx264")) return *used = "h264", c;
    if (const AVCodec* c = avcodec_find_encoder(AV_CODEC_ID_H264)) return *used = "h264", c;
  }
  if (const AVCodec* c = avcodec_find_encoder(AV_CODEC_ID_MPEG4)) return *used = "mpeg4", c;
  return nullptr;
}

int open_writer(Writer& w, const char* path, const char* codec, double fps, int width, int height, double bit_rate_bps,
                std::string& err) {
  int rc = avformat_alloc_output_context2(&w.fmt, nullptr, nullptr, path);
  if (rc < 0 || !w.fmt) return err = "no container for this file name (.mp4, .mkv, .avi): " + av_error(rc), -1;
  const AVCodec* c = find_encoder(codec, &w.codec);
  if (!c) return err = "FFmpeg has neither an H.264 nor an MPEG-4 encoder", -1;
  w.stream = avformat_new_stream(w.fmt, nullptr);
  w.enc = avcodec_alloc_context3(c);
  w.frame = av_frame_alloc();
  w.packet = av_packet_alloc();
  if (!w.stream || !w.enc || !w.frame || !w.packet) return err = "out of memory", -1;
  // Frame rates as a rational with a millisecond-fine denominator (15, 29.97, 30 Hz exactly).
  const AVRational rate = av_d2q(fps, 100000);
  w.enc->width = width;
  w.enc->height = height;
  w.enc->time_base = av_inv_q(rate);
  w.enc->framerate = rate;
  w.enc->pix_fmt = AV_PIX_FMT_YUV420P;
  w.enc->gop_size = std::max(1, int(fps * 2 + 0.5));  // a key frame every 2 s, as CCTV recorders do
  // Average bit rate with a one-second buffer: the rate a recorder is set to.
  w.enc->bit_rate = int64_t(bit_rate_bps);
  w.enc->rc_max_rate = int64_t(bit_rate_bps);
  w.enc->rc_buffer_size = int(std::min(bit_rate_bps, 2e9));
  if (w.codec == "h264" && w.enc->priv_data) {
    av_opt_set(w.enc->priv_data, "preset", "medium", 0);
    av_opt_set(w.enc->priv_data, "threads", "1", 0);  // deterministic output, whatever the core count
  }
  w.enc->thread_count = 1;
  if (w.fmt->oformat->flags & AVFMT_GLOBALHEADER) w.enc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  w.enc->flags |= AV_CODEC_FLAG_BITEXACT;
  w.fmt->flags |= AVFMT_FLAG_BITEXACT;
  if ((rc = avcodec_open2(w.enc, c, nullptr)) < 0) return err = "cannot open the " + w.codec + " encoder: " + av_error(rc), -1;
  if ((rc = avcodec_parameters_from_context(w.stream->codecpar, w.enc)) < 0) return err = av_error(rc), -1;
  w.stream->time_base = w.enc->time_base;
  if (!(w.fmt->oformat->flags & AVFMT_NOFILE) && (rc = avio_open(&w.fmt->pb, path, AVIO_FLAG_WRITE)) < 0)
    return err = "cannot create the file: " + av_error(rc), -1;
  if ((rc = avformat_write_header(w.fmt, nullptr)) < 0) return err = "cannot write the header: " + av_error(rc), -1;
  w.header_written = true;
  w.frame->format = AV_PIX_FMT_YUV420P;
  w.frame->width = width;
  w.frame->height = height;
  if ((rc = av_frame_get_buffer(w.frame, 0)) < 0) return err = av_error(rc), -1;
  w.sws = sws_getContext(width, height, AV_PIX_FMT_BGR24, width, height, AV_PIX_FMT_YUV420P, SWS_BICUBIC | SWS_ACCURATE_RND,
                         nullptr, nullptr, nullptr);
  if (!w.sws) return err = "no BGR -> YUV 4:2:0 conversion", -1;
  return 0;
}

}  // namespace

extern "C" {

// ---- reading (libavformat + libavcodec)

// 0: open (*handle set), -1: not readable (message in err).
__attribute__((visibility("default"))) int pipescan_video_open(const char* path, void** handle, double* fps,
                                                               long* frames, char* err, size_t err_size) {
  av_log_set_level(AV_LOG_ERROR);
  auto r = std::make_unique<Reader>();
  std::string e;
  if (open_reader(*r, path, e) != 0) return set_error(err, err_size, e), -1;
  *fps = r->fps;
  *frames = r->frames;
  *handle = r.release();
  return 0;
}

// 1: a frame (BGR, its presentation time in ms from the stream's start), 0: the end, -1: error.
__attribute__((visibility("default"))) int pipescan_video_read(void* handle, cv::Mat* out, double* t_ms, char* err,
                                                               size_t err_size) {
  std::string e;
  const int rc = static_cast<Reader*>(handle)->next(*out, *t_ms, e);
  if (rc < 0) set_error(err, err_size, e);
  return rc;
}

__attribute__((visibility("default"))) void pipescan_video_close(void* handle) { delete static_cast<Reader*>(handle); }

// ---- writing (libavcodec)

// 0: open; codec_used gets "h264" or "mpeg4". -1: message in err.
__attribute__((visibility("default"))) int pipescan_video_create(const char* path, const char* codec, double fps,
                                                                 int width, int height, double bit_rate_bps,
                                                                 void** handle, char* codec_used, size_t codec_size,
                                                                 char* err, size_t err_size) {
  av_log_set_level(AV_LOG_ERROR);  // not x264's statistics on stderr
  auto w = std::make_unique<Writer>();
  std::string e;
  if (open_writer(*w, path, codec, fps, width, height, bit_rate_bps, e) != 0) return set_error(err, err_size, e), -1;
  set_error(codec_used, codec_size, w->codec);
  *handle = w.release();
  return 0;
}

// One BGR frame of the writer's size. 0 ok, -1 error.
__attribute__((visibility("default"))) int pipescan_video_write(void* handle, const cv::Mat* bgr, char* err,
                                                                size_t err_size) {
  auto* w = static_cast<Writer*>(handle);
  int rc = av_frame_make_writable(w->frame);
  if (rc < 0) return set_error(err, err_size, av_error(rc)), -1;
  const uint8_t* src[1] = {bgr->data};
  const int stride[1] = {int(bgr->step[0])};
  sws_scale(w->sws, src, stride, 0, bgr->rows, w->frame->data, w->frame->linesize);
  w->frame->pts = w->next_pts++;
  if ((rc = w->drain(w->frame)) < 0) return set_error(err, err_size, "encoding: " + av_error(rc)), -1;
  return 0;
}

// Flushes and closes; 0 ok, -1 error (the file is then incomplete). Frees the handle either way.
__attribute__((visibility("default"))) int pipescan_video_finish(void* handle, char* err, size_t err_size) {
  std::unique_ptr<Writer> w(static_cast<Writer*>(handle));
  int rc = w->drain(nullptr);
  if (rc >= 0) rc = av_write_trailer(w->fmt);
  if (rc < 0) return set_error(err, err_size, "finishing: " + av_error(rc)), -1;
  if (w->fmt->pb && (rc = avio_closep(&w->fmt->pb)) < 0) return set_error(err, err_size, av_error(rc)), -1;
  return 0;
}

// Frees a writer without finishing it (an error on the way).
__attribute__((visibility("default"))) void pipescan_video_abandon(void* handle) { delete static_cast<Writer*>(handle); }

}  // extern "C"
