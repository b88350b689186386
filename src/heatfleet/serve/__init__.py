"""The live loop (STAR §1.1, §2): camera detections in, one heatmap frame per second, the
forecast, the cost map, fields and each robot's next command out, behind a versioned HTTP API
and a live page; the frames recorded to Parquet so that operation feeds the DAG."""
