# A splash render on Kubernetes, in three Jobs run one after the other (Kubernetes has no
# dependencies between Jobs: apply each phase by its label and wait for it to complete, as
# docs/parts.md shows):
#   1. splash-simulate: the simulation once (no GL), the state at the start of each part;
#   2. splash-render: an Indexed Job, one part per index ($JOB_COMPLETION_INDEX), all at once;
#   3. splash-assemble: checks every frame and makes the video.
# They share one volume (the claim `splash-data`, ReadWriteMany, mounted at /data). The image is
# yours: any image with splash on PATH, Mesa's EGL (libegl1, libegl-mesa0, libgl1-mesa-dri) and
# ffmpeg. The parts' count is written twice, as `completions` and in `--part auto/4`: keep them
# equal. tests/integration/kubernetes.rs parses this file and runs each command locally.
apiVersion: batch/v1
kind: Job
metadata:
  name: splash-simulate
  labels:
    splash-phase: simulate
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: splash
          image: splash:latest
          command: ["splash"]
          args: ["simulate", "sph-emitter", "--out", "/data/sim", "--checkpoints-for", "4",
                 "--frames", "400", "--width", "1280", "--height", "720"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: splash-data
---
apiVersion: batch/v1
kind: Job
metadata:
  name: splash-render
  labels:
    splash-phase: render
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  # A lost pod reruns its own index only; a rerun part rewrites only its own frames.
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: splash
          image: splash:latest
          command: ["splash"]
          args: ["render", "sph-emitter", "--out", "/data/frames", "-q",
                 "--part", "auto/4", "--checkpoints", "/data/sim",
                 "--frames", "400", "--width", "1280", "--height", "720"]
          resources:
            requests:
              cpu: "2"
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: splash-data
---
apiVersion: batch/v1
kind: Job
metadata:
  name: splash-assemble
  labels:
    splash-phase: assemble
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: splash
          image: splash:latest
          command: ["splash"]
          args: ["assemble", "/data/frames", "--video", "/data/video.mp4"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: splash-data
