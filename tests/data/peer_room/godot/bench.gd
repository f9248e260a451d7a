# Frame timing for the peer comparison: after WARMUP frames, the wall time
# of each of FRAMES frames (OS ticks between _process calls, vsync off), then
# the median and the 10th/90th percentiles, printed on one line, and quit.
extends Spatial

const WARMUP = 30
const FRAMES = 120
var frame = 0
var last = 0
var times = []

func _process(_delta):
	var now = OS.get_ticks_usec()
	if frame > WARMUP:
		times.append((now - last) / 1000.0)
	last = now
	frame += 1
	if times.size() >= FRAMES:
		times.sort()
		var n = times.size()
		print("godot frame ms: median %.2f p10 %.2f p90 %.2f n %d driver %s" % [times[n / 2], times[n / 10], times[n * 9 / 10], n, OS.get_current_video_driver()])
		if OS.get_environment("PEER_SHOT") != "":
			get_viewport().get_texture().get_data().save_png(OS.get_environment("PEER_SHOT"))
		get_tree().quit()
