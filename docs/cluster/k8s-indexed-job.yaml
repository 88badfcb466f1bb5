# A long clip seen by one eye, as a Kubernetes Indexed Job: pod I of 16 renders every frame
# whose number modulo 16 is I into /data/parts/part-I/; when the Job has completed, one more
# pod (the second document) encodes the union as one MP4. The image `vsi:latest` is the vsi
# binary on a slim base (build it with `cargo build --release` and copy target/release/vsi);
# /data is a volume holding clip/ and depth/.
apiVersion: batch/v1
kind: Job
metadata:
  name: vsi-video
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: vsi
          image: vsi:latest
          workingDir: /data
          command: ["/bin/sh", "-c"]
          args:
            - >-
              vsi video keratoconus
              --frames 'clip/%04d.png' --depth-frames 'depth/%04d.exr'
              --fov-deg 60 --fps 30 --quiet
              --shard "${JOB_COMPLETION_INDEX}/16"
              -o "parts/part-${JOB_COMPLETION_INDEX}/%04d.png"
          env:
            - name: RAYON_NUM_THREADS
              value: "4"
          resources:
            requests: { cpu: "4", memory: 8Gi }
            limits: { memory: 8Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: vsi-data }
---
apiVersion: batch/v1
kind: Job
metadata:
  name: vsi-video-join
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: join
          image: vsi:latest
          workingDir: /data
          command: ["vsi", "video", "join", "parts/part-*/%04d.png", "--fps", "30", "-o", "seen.mp4"]
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: vsi-data }
