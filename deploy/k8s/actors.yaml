# Striker actors on Kubernetes: one pod per actor, `replicas` = actors.
# A StatefulSet gives every pod a stable ordinal, which becomes its actor id
# (the `apps.kubernetes.io/pod-index` label, Kubernetes >= 1.28), so actor 3
# keeps id 3 and its credentials across restarts. deploy/README.md has the
# whole procedure (image, credentials, the learner, scaling).
#
#   kubectl create secret generic striker-actor-credentials \
#     --from-file=ca.pem --from-file=actor-0.password --from-file=actor-1.password ...
#   kubectl apply -f deploy/k8s/actors.yaml
#   kubectl scale statefulset striker-actor --replicas=8
#
# The learner runs outside the cluster or in its own pod; set its address in
# the ConfigMap below (its TLS certificate must name that host).
apiVersion: v1
kind: ConfigMap
metadata:
  name: striker-actor
  labels:
    app.kubernetes.io/name: striker-actor
data:
  learner: "tls/learner.striker.svc:7447"
  envs: "8"
  task: "cartpole"
---
# Headless: the StatefulSet's pods get stable names; actors serve nothing.
apiVersion: v1
kind: Service
metadata:
  name: striker-actor
  labels:
    app.kubernetes.io/name: striker-actor
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: striker-actor
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: striker-actor
  labels:
    app.kubernetes.io/name: striker-actor
spec:
  replicas: 4
  serviceName: striker-actor
  # Actors are independent: start and stop them all at once.
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: striker-actor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: striker-actor
    spec:
      # SIGTERM: the actor finishes its chunk and sends its last heartbeat.
      terminationGracePeriodSeconds: 10
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        # The secret's files are group-readable by this group only.
        fsGroup: 65532
      containers:
        - name: actor
          image: striker:latest
          env:
            - name: ACTOR_ID
              valueFrom:
                fieldRef:
                  fieldPath: metadata.labels['apps.kubernetes.io/pod-index']
            - name: LEARNER
              valueFrom:
                configMapKeyRef: {name: striker-actor, key: learner}
            - name: ENVS
              valueFrom:
                configMapKeyRef: {name: striker-actor, key: envs}
            - name: TASK
              valueFrom:
                configMapKeyRef: {name: striker-actor, key: task}
          command: ["/usr/local/bin/striker"]
          args:
            - actor
            - --connect
            - $(LEARNER)
            - --envs
            - $(ENVS)
            - --task
            - $(TASK)
            - --id
            - $(ACTOR_ID)
            - --user
            - actor-$(ACTOR_ID)
            - --password-file
            - /etc/striker/actor-$(ACTOR_ID).password
            - --tls-ca
            - /etc/striker/ca.pem
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - name: credentials
              mountPath: /etc/striker
              readOnly: true
      volumes:
        - name: credentials
          secret:
            secretName: striker-actor-credentials
            defaultMode: 0440
